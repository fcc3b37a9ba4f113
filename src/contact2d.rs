//! Area contact with round fingertips (thesis Chapter 5): the event-driven squeeze.
//!
//! Two rigid fingers with semicircular tips of radius r touch the object at boundary nodes
//! p_i (still finger F1) and p_j (moving finger F2), tip centres on the outward normals. F2
//! translates toward F1 by the squeeze depth d. Every boundary node is free, sticking (its
//! polar angle on the tip is fixed in the finger's frame, (5.1)) or sliding (on the tip circle
//! with its force on a friction-cone edge, (5.2)).
//!
//! At a depth d and a contact configuration the unknowns are the contact forces f_k and the
//! rigid motion y; the displacements of boundary nodes are δ = C f + N y with C = K⁺ between
//! boundary DOFs (the compliance engine) and N the rigid basis. The equations are equilibrium
//! Nᵀf = 0, the position of every sticking node, and for every sliding node the tip circle and
//! the cone-edge condition; sliding makes them non-linear, and Newton's method (warm-started
//! from the previous depth) solves them. The squeeze advances in steps; when a step crosses an
//! event (A new contact, B contact break, C stick→slip, D slip→stick) the event depth is
//! located by bisection to a tolerance, the configuration updated, and the squeeze continues.

use nalgebra::{DMatrix, DVector, Point2, Rotation2, Vector2};

use crate::grasp::{GraspError, SqueezeSolver};

/// Errors of the area-contact squeeze.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AreaContactError {
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// A parameter is out of range.
    #[error("invalid {name} = {value}: {why}")]
    Invalid {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    /// The engine cannot give the boundary compliance (interior nodes without stored columns).
    #[error("the squeeze engine does not provide the boundary compliance for node {node}")]
    NoCompliance { node: usize },
    /// Newton's method failed for a contact configuration.
    #[error("the contact equations did not converge at depth {depth:.6e} m (residual {residual:.3e})")]
    NoConvergence { depth: f64, residual: f64 },
}

/// Which finger (1 = still, 2 = moving, as in the thesis and the CLI).
pub type Finger = u8;

/// Contact mode of a node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// Sticking at polar angle `theta` in the finger's frame.
    Stick { theta: f64 },
    /// Sliding, the force on the cone edge rotated by `side`·φ from the normal (side = ±1).
    Slip { side: f64 },
}

/// One node in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub node: usize,
    pub finger: Finger,
    pub mode: Mode,
}

/// The four events of §5.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaEventKind {
    NewContact,
    Break,
    StickToSlip,
    SlipToStick,
}

/// An event located in depth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Event {
    pub depth: f64,
    pub node: usize,
    pub finger: Finger,
    pub kind: AreaEventKind,
}

/// Parameters of an area-contact squeeze.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaSqueezeParams {
    /// Node under the still finger F1.
    pub still: usize,
    /// Node under the moving finger F2.
    pub moving: usize,
    /// Fingertip radius r (m).
    pub radius: f64,
    /// Coefficient of friction μ.
    pub mu: f64,
    /// Target squeeze depth (m).
    pub depth: f64,
    /// Step of the depth between event checks (m); default depth / 100.
    pub step: Option<f64>,
    /// Tolerance to which event depths are located (m); default step / 1000.
    pub tolerance: Option<f64>,
    /// Newton iterations per solve before a step is halved (default 40).
    pub newton_iterations: Option<usize>,
}

/// The state at one depth.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaState {
    pub depth: f64,
    pub contacts: Vec<Contact>,
    /// Contact forces (the fingers on the object), one per contact.
    pub forces: Vec<Vector2<f64>>,
    /// Displaced positions of the contact nodes.
    pub positions: Vec<Point2<f64>>,
    /// Polar angles of the contact nodes on their tips (world frame).
    pub angles: Vec<f64>,
    /// Finger rotations α₁, α₂ at this depth (local angle = world angle − α).
    pub alpha: [f64; 2],
    /// Rigid-motion coefficients.
    rigid: [f64; 3],
}

impl AreaState {
    /// Coefficients of the rigid motion in the engine's basis.
    pub fn rigid(&self) -> [f64; 3] {
        self.rigid
    }

    /// Total force finger `f` applies to the object.
    pub fn finger_force(&self, f: Finger) -> Vector2<f64> {
        self.contacts
            .iter()
            .zip(&self.forces)
            .filter(|(c, _)| c.finger == f)
            .map(|(_, v)| *v)
            .sum()
    }
}

/// The outcome of an area-contact squeeze.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaSqueezeResult {
    pub success: bool,
    pub reason: Option<String>,
    pub events: Vec<Event>,
    /// The state right after each event (same order as `events`).
    pub at_events: Vec<AreaState>,
    /// The state at the end (target depth, or where the squeeze failed).
    pub final_state: AreaState,
    /// Work done by the moving finger ∫ F₂·dir dd (J).
    pub work: f64,
    /// Accepted depths and the moving finger's force along its motion, for force profiles.
    pub history: Vec<(f64, f64)>,
    /// The state at every accepted step and right after every event, by increasing depth.
    pub states: Vec<AreaState>,
    /// Steps halved because Newton's method did not converge on the full step.
    pub step_halvings: usize,
}

impl AreaSqueezeResult {
    /// The last recorded state at or before `depth` (the first state for smaller depths).
    pub fn state_at(&self, depth: f64) -> &AreaState {
        let i = self.states.partition_point(|s| s.depth <= depth);
        &self.states[i.saturating_sub(1)]
    }
}

/// The area-contact squeeze solver on one mesh (uses the engine's boundary compliance).
pub struct AreaSqueeze<'a> {
    solver: &'a SqueezeSolver,
    p: AreaSqueezeParams,
    /// Tip centres at depth 0.
    o: [Point2<f64>; 2],
    /// Unit direction of the moving finger's motion.
    dir: Vector2<f64>,
    /// Boundary nodes (candidates for contact).
    boundary: Vec<usize>,
    half: f64,
    /// Finger rotations α₁(d), α₂(d) (rad).
    rotation: Box<dyn Fn(f64) -> [f64; 2] + 'a>,
}

fn e(theta: f64) -> Vector2<f64> {
    Vector2::new(theta.cos(), theta.sin())
}

impl<'a> AreaSqueeze<'a> {
    /// Sets up the squeeze; the fingertip centres are placed on the outward normals.
    pub fn new(solver: &'a SqueezeSolver, p: AreaSqueezeParams) -> Result<Self, AreaContactError> {
        let mesh = solver.mesh();
        let check = |name, v: f64, ok: bool, why| {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(AreaContactError::Invalid { name, value: v, why })
            }
        };
        check(
            "radius",
            p.radius,
            p.radius > 0.0,
            "the fingertip radius must be positive",
        )?;
        check("mu", p.mu, p.mu >= 0.0, "friction must be non-negative")?;
        check(
            "depth",
            p.depth,
            p.depth > 0.0,
            "the squeeze depth must be positive",
        )?;
        if let Some(its) = p.newton_iterations {
            check(
                "newton_iterations",
                its as f64,
                its > 0,
                "at least one Newton iteration is needed",
            )?;
        }
        if p.still == p.moving {
            return Err(GraspError::CoincidentFingers { node: p.still }.into());
        }
        for n in [p.still, p.moving] {
            if mesh.boundary_position(n).is_none() {
                return Err(GraspError::NotOnBoundary { node: n }.into());
            }
        }
        let v = mesh.vertices();
        let normal = |k: usize| {
            let pos = mesh.boundary_position(k).expect("checked");
            let (a, b) = mesh.loops()[pos.loop_index].neighbours(pos.position);
            let t = (v[b] - v[a]).normalize();
            Vector2::new(t.y, -t.x) // outward: the object is on the left of the loop direction
        };
        let o = [
            v[p.still] + normal(p.still) * p.radius,
            v[p.moving] + normal(p.moving) * p.radius,
        ];
        let dir = (v[p.still] - v[p.moving]).normalize();
        let boundary: Vec<usize> = mesh
            .loops()
            .iter()
            .flat_map(|l| l.nodes.iter().copied())
            .collect();
        for &b in &boundary {
            if solver.compliance(b, 0, b, 0).is_none() {
                return Err(AreaContactError::NoCompliance { node: b });
            }
        }
        Ok(Self {
            solver,
            p,
            o,
            dir,
            boundary,
            half: p.mu.atan(),
            rotation: Box::new(|_| [0.0, 0.0]),
        })
    }

    /// Lets the fingers rotate by α₁(d), α₂(d) during the squeeze (§5.4).
    pub fn with_rotation(mut self, rotation: impl Fn(f64) -> [f64; 2] + 'a) -> Self {
        self.rotation = Box::new(rotation);
        self
    }

    /// Tip centre of finger f at depth d.
    pub fn centre(&self, f: Finger, d: f64) -> Point2<f64> {
        if f == 1 {
            self.o[0]
        } else {
            self.o[1] + self.dir * d
        }
    }

    /// The compliance entry between (node `a`, component `ca`) and (node `b`, component `cb`);
    /// [`AreaContactError::NoCompliance`] when the engine does not provide it (never a silent 0).
    fn compliance(&self, a: usize, ca: usize, b: usize, cb: usize) -> Result<f64, AreaContactError> {
        self.solver
            .compliance(a, ca, b, cb)
            .ok_or(AreaContactError::NoCompliance { node: a })
    }

    /// Displacement of node k for unknowns x (forces of `contacts`, then rigid y).
    fn displacement(
        &self,
        contacts: &[Contact],
        x: &DVector<f64>,
        k: usize,
    ) -> Result<Vector2<f64>, AreaContactError> {
        let mut u = Vector2::zeros();
        for (c, ct) in contacts.iter().enumerate() {
            for row in 0..2 {
                for col in 0..2 {
                    u[row] += self.compliance(k, row, ct.node, col)? * x[2 * c + col];
                }
            }
        }
        let nr = self.solver.rigid_rows(k);
        let m = 2 * contacts.len();
        for row in 0..2 {
            u[row] += nr[row][0] * x[m] + nr[row][1] * x[m + 1] + nr[row][2] * x[m + 2];
        }
        Ok(u)
    }

    /// Solves the contact equations at depth d for `contacts`, from the initial guess `x0`.
    fn solve(
        &self,
        contacts: &[Contact],
        d: f64,
        x0: &DVector<f64>,
    ) -> Result<DVector<f64>, AreaContactError> {
        let v = self.solver.mesh().vertices();
        let c = contacts.len();
        let nx = 2 * c + 3;
        // The linear map x → δ_k for each contact node (2 × nx), built once per solve.
        let maps: Vec<DMatrix<f64>> = contacts
            .iter()
            .map(|ct| {
                let mut a = DMatrix::zeros(2, nx);
                for (l, other) in contacts.iter().enumerate() {
                    for row in 0..2 {
                        for col in 0..2 {
                            a[(row, 2 * l + col)] = self.compliance(ct.node, row, other.node, col)?;
                        }
                    }
                }
                let nr = self.solver.rigid_rows(ct.node);
                for row in 0..2 {
                    for m in 0..3 {
                        a[(row, 2 * c + m)] = nr[row][m];
                    }
                }
                Ok(a)
            })
            .collect::<Result<_, AreaContactError>>()?;
        let alpha = (self.rotation)(d);
        let mut x = x0.clone();
        let rscale = self.p.radius;
        for _iter in 0..self.p.newton_iterations.unwrap_or(NEWTON_ITERATIONS) {
            let mut r = DVector::zeros(nx);
            let mut jac = DMatrix::zeros(nx, nx);
            // Equilibrium: Nᵀ f = 0 (rows 0..3).
            for (l, ct) in contacts.iter().enumerate() {
                let nr = self.solver.rigid_rows(ct.node);
                for m in 0..3 {
                    for row in 0..2 {
                        jac[(m, 2 * l + row)] += nr[row][m];
                        r[m] += nr[row][m] * x[2 * l + row];
                    }
                }
            }
            for (l, ct) in contacts.iter().enumerate() {
                let delta = &maps[l] * &x;
                let pos = v[ct.node] + Vector2::new(delta[0], delta[1]);
                let o = self.centre(ct.finger, d);
                let a = alpha[(ct.finger - 1) as usize];
                let row0 = 3 + 2 * l;
                match ct.mode {
                    Mode::Stick { theta } => {
                        let target = o + e(theta + a) * self.p.radius;
                        let res = pos - target;
                        for row in 0..2 {
                            r[row0 + row] = res[row] / rscale;
                            for k in 0..nx {
                                jac[(row0 + row, k)] = maps[l][(row, k)] / rscale;
                            }
                        }
                    }
                    Mode::Slip { side } => {
                        let u = pos - o;
                        // On the tip circle.
                        r[row0] = (u.norm_squared() - self.p.radius * self.p.radius) / (rscale * rscale);
                        for k in 0..nx {
                            jac[(row0, k)] =
                                2.0 * (u.x * maps[l][(0, k)] + u.y * maps[l][(1, k)]) / (rscale * rscale);
                        }
                        // Force on the cone edge: f × R(side φ) u = 0 (scaled by |u| = r).
                        let rot = Rotation2::new(side * self.half);
                        let b = rot * u;
                        let f = Vector2::new(x[2 * l], x[2 * l + 1]);
                        r[row0 + 1] = f.perp(&b) / rscale;
                        jac[(row0 + 1, 2 * l)] += b.y / rscale;
                        jac[(row0 + 1, 2 * l + 1)] += -b.x / rscale;
                        // ∂/∂u of f × R u = (Rᵀ J f)·du with J f = (−f_y, f_x).
                        let w = rot.inverse() * Vector2::new(-f.y, f.x);
                        for k in 0..nx {
                            jac[(row0 + 1, k)] += (w.x * maps[l][(0, k)] + w.y * maps[l][(1, k)]) / rscale;
                        }
                    }
                }
            }
            // The equilibrium rows are forces (N), the others lengths over the tip radius:
            // scale the forces by their size, so that stiff materials (kN forces) converge to
            // the same relative accuracy as soft ones.
            let fscale = (0..2 * c)
                .map(|i| x[i].abs())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            let scaled = (0..nx)
                .map(|i| if i < 3 { r[i] / fscale } else { r[i] })
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            let norm = r.norm();
            if scaled < NEWTON_TOL || norm < 1e-12 {
                return Ok(x);
            }
            let step = jac.lu().solve(&(-&r)).ok_or(AreaContactError::NoConvergence {
                depth: d,
                residual: norm,
            })?;
            x += step;
            if !x.iter().all(|v| v.is_finite()) {
                return Err(AreaContactError::NoConvergence {
                    depth: d,
                    residual: f64::NAN,
                });
            }
        }
        Err(AreaContactError::NoConvergence {
            depth: d,
            residual: f64::NAN,
        })
    }

    fn state(&self, contacts: &[Contact], d: f64, x: &DVector<f64>) -> Result<AreaState, AreaContactError> {
        let v = self.solver.mesh().vertices();
        let c = contacts.len();
        let mut positions = Vec::with_capacity(c);
        let mut angles = Vec::with_capacity(c);
        for ct in contacts {
            let p = v[ct.node] + self.displacement(contacts, x, ct.node)?;
            let u = p - self.centre(ct.finger, d);
            positions.push(p);
            angles.push(u.y.atan2(u.x));
        }
        Ok(AreaState {
            depth: d,
            contacts: contacts.to_vec(),
            forces: (0..c).map(|l| Vector2::new(x[2 * l], x[2 * l + 1])).collect(),
            positions,
            angles,
            alpha: (self.rotation)(d),
            rigid: [x[2 * c], x[2 * c + 1], x[2 * c + 2]],
        })
    }

    /// Whether any event has happened at state `s` (reached from `prev`).
    fn detect(
        &self,
        prev: &AreaState,
        s: &AreaState,
        x: &DVector<f64>,
    ) -> Result<Option<(usize, Finger, AreaEventKind)>, AreaContactError> {
        Ok(self.detect_all(prev, s, x)?.into_iter().next())
    }

    /// Every event that has happened at state `s` (reached from `prev` over one step): events
    /// closer together than the location tolerance (mirror pairs, say) are applied together.
    fn detect_all(
        &self,
        prev: &AreaState,
        s: &AreaState,
        x: &DVector<f64>,
    ) -> Result<Vec<(usize, Finger, AreaEventKind)>, AreaContactError> {
        let mut out = Vec::new();
        let v = self.solver.mesh().vertices();
        let alpha = (self.rotation)(s.depth);
        let alpha_prev = (self.rotation)(prev.depth);
        for (l, ct) in s.contacts.iter().enumerate() {
            let f = s.forces[l];
            let n = e(s.angles[l]);
            // B: the finger pulls instead of pushing.
            if f.dot(&n) < -1e-14 * (1.0 + f.norm()) {
                out.push((ct.node, ct.finger, AreaEventKind::Break));
                continue;
            }
            match ct.mode {
                Mode::Stick { .. } => {
                    let angle = n.perp(&f).atan2(n.dot(&f));
                    if f.norm() > 0.0 && angle.abs() > self.half + 1e-12 {
                        out.push((ct.node, ct.finger, AreaEventKind::StickToSlip));
                    }
                }
                Mode::Slip { side } => {
                    // Friction on the object points to +side along the tip; the node then slides
                    // toward −side in the finger frame. A reversal means it sticks (dθ/dd = 0).
                    if let Some(lp) = prev.contacts.iter().position(|c| c.node == ct.node) {
                        let a = (ct.finger - 1) as usize;
                        let dtheta = wrap(s.angles[l] - alpha[a] - (prev.angles[lp] - alpha_prev[a]));
                        if dtheta * side > 1e-13 {
                            out.push((ct.node, ct.finger, AreaEventKind::SlipToStick));
                        }
                    }
                }
            }
        }
        // A: a free boundary node enters a fingertip.
        for &k in &self.boundary {
            if s.contacts.iter().any(|c| c.node == k) {
                continue;
            }
            let p = v[k] + self.displacement(&s.contacts, x, k)?;
            for f in [1u8, 2] {
                if (p - self.centre(f, s.depth)).norm() < self.p.radius * (1.0 - 1e-12) {
                    out.push((k, f, AreaEventKind::NewContact));
                    break;
                }
            }
        }
        Ok(out)
    }

    /// Runs the squeeze from depth 0 to the target depth.
    pub fn run(&self) -> Result<AreaSqueezeResult, AreaContactError> {
        let v = self.solver.mesh().vertices();
        let h = self.p.step.unwrap_or(self.p.depth / 100.0);
        let tol = self.p.tolerance.unwrap_or(h / 1000.0);
        if !(h > 0.0 && tol > 0.0 && h.is_finite() && tol.is_finite()) {
            return Err(AreaContactError::Invalid {
                name: "step",
                value: h,
                why: "the step and the tolerance must be positive",
            });
        }
        let angle0 = |k: usize, f: Finger| {
            let u = v[k] - self.centre(f, 0.0);
            u.y.atan2(u.x)
        };
        let mut contacts = vec![
            Contact {
                node: self.p.still,
                finger: 1,
                mode: Mode::Stick {
                    theta: angle0(self.p.still, 1),
                },
            },
            Contact {
                node: self.p.moving,
                finger: 2,
                mode: Mode::Stick {
                    theta: angle0(self.p.moving, 2),
                },
            },
        ];
        let mut x = DVector::zeros(2 * contacts.len() + 3);
        let mut state = self.state(&contacts, 0.0, &x)?;
        let mut events = Vec::new();
        let mut at_events = Vec::new();
        let mut work = 0.0;
        let mut history = vec![(0.0, 0.0)];
        let mut states = vec![state.clone()];
        let mut d = 0.0;
        let mut guard = 0usize;
        let mut halvings = 0usize;
        while d < self.p.depth - 1e-15 {
            guard += 1;
            if guard > 100_000 {
                return Err(AreaContactError::NoConvergence {
                    depth: d,
                    residual: f64::NAN,
                });
            }
            // A Newton failure (a hard configuration right after an event, say) halves the step
            // until it is below the location tolerance, then reports the failure.
            let mut step = h;
            let (d1, x1) = loop {
                let d1 = (d + step).min(self.p.depth);
                match self.solve(&contacts, d1, &x) {
                    Ok(x1) => break (d1, x1),
                    Err(AreaContactError::NoConvergence { .. }) if step > tol => {
                        step *= 0.5;
                        halvings += 1;
                    }
                    Err(e) => return Err(e),
                }
            };
            let s1 = self.state(&contacts, d1, &x1)?;
            let Some(_) = self.detect(&state, &s1, &x1)? else {
                work += 0.5
                    * (state.finger_force(2).dot(&self.dir) + s1.finger_force(2).dot(&self.dir))
                    * (d1 - d);
                history.push((d1, s1.finger_force(2).dot(&self.dir)));
                states.push(s1.clone());
                d = d1;
                x = x1;
                state = s1;
                continue;
            };
            // Locate the event depth by bisection with the configuration fixed.
            let (mut lo, mut hi) = (d, d1);
            let (mut x_lo, mut s_lo) = (x.clone(), state.clone());
            let (mut x_hi, mut s_hi) = (x1, s1);
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                let xm = self.solve(&contacts, mid, &x_lo)?;
                let sm = self.state(&contacts, mid, &xm)?;
                if self.detect(&s_lo, &sm, &xm)?.is_some() {
                    hi = mid;
                    x_hi = xm;
                    s_hi = sm;
                } else {
                    lo = mid;
                    x_lo = xm;
                    s_lo = sm;
                }
            }
            let found = self.detect_all(&s_lo, &s_hi, &x_hi)?;
            work +=
                0.5 * (state.finger_force(2).dot(&self.dir) + s_hi.finger_force(2).dot(&self.dir)) * (hi - d);
            d = hi;
            // Update the configuration with every event found at this depth.
            let alpha = (self.rotation)(d);
            let mut xs: Vec<f64> = x_hi.iter().copied().collect();
            let before = contacts.clone();
            let mut removed = Vec::new();
            for &(node, finger, kind) in &found {
                let idx = before.iter().position(|c| c.node == node);
                match kind {
                    AreaEventKind::NewContact => {
                        let u = v[node] + self.displacement(&before, &x_hi, node)? - self.centre(finger, d);
                        let theta = u.y.atan2(u.x) - alpha[(finger - 1) as usize];
                        contacts.push(Contact {
                            node,
                            finger,
                            mode: Mode::Stick { theta },
                        });
                        let at = 2 * (contacts.len() - 1);
                        xs.splice(at..at, [0.0, 0.0]);
                    }
                    AreaEventKind::Break => removed.push(node),
                    AreaEventKind::StickToSlip => {
                        let i = idx.expect("a slipping node is in contact");
                        let n = e(s_hi.angles[i]);
                        let f = s_hi.forces[i];
                        contacts[i].mode = Mode::Slip {
                            side: n.perp(&f).signum(),
                        };
                    }
                    AreaEventKind::SlipToStick => {
                        let i = idx.expect("a sticking node is in contact");
                        contacts[i].mode = Mode::Stick {
                            theta: s_hi.angles[i] - alpha[(finger - 1) as usize],
                        };
                    }
                }
                events.push(Event {
                    depth: d,
                    node,
                    finger,
                    kind,
                });
            }
            for node in removed {
                let i = contacts.iter().position(|c| c.node == node).expect("in contact");
                contacts.remove(i);
                xs.drain(2 * i..2 * i + 2);
            }
            x = self.solve(&contacts, d, &DVector::from_vec(xs))?;
            state = self.state(&contacts, d, &x)?;
            history.push((d, state.finger_force(2).dot(&self.dir)));
            states.push(state.clone());
            for _ in 0..found.len() {
                at_events.push(state.clone());
            }
            // Failure: every contact on one finger slides, or a finger lost all contact.
            for f in [1u8, 2] {
                let on: Vec<&Contact> = contacts.iter().filter(|c| c.finger == f).collect();
                if on.is_empty() || on.iter().all(|c| matches!(c.mode, Mode::Slip { .. })) {
                    let reason = if on.is_empty() {
                        format!("finger {f} lost contact at depth {d:.4e} m: the object escapes")
                    } else {
                        format!("every contact on finger {f} slides at depth {d:.4e} m: the object escapes")
                    };
                    return Ok(AreaSqueezeResult {
                        success: false,
                        reason: Some(reason),
                        events,
                        at_events,
                        final_state: state,
                        work,
                        history,
                        states,
                        step_halvings: halvings,
                    });
                }
            }
        }
        Ok(AreaSqueezeResult {
            success: true,
            reason: None,
            events,
            at_events,
            final_state: state,
            work,
            history,
            states,
            step_halvings: halvings,
        })
    }

    /// The displacement of every node (2n entries) in a state: δ = K⁺F + N y.
    pub fn field(&self, state: &AreaState) -> Result<Vec<f64>, AreaContactError> {
        let n = self.solver.mesh().num_vertices();
        let mut load = vec![0.0; 2 * n];
        for (ct, f) in state.contacts.iter().zip(&state.forces) {
            load[2 * ct.node] += f.x;
            load[2 * ct.node + 1] += f.y;
        }
        let mut u = self.solver.apply_pseudo_inverse(&load)?;
        for k in 0..n {
            let nr = self.solver.rigid_rows(k);
            for row in 0..2 {
                u[2 * k + row] += (0..3).map(|m| nr[row][m] * state.rigid[m]).sum::<f64>();
            }
        }
        Ok(u)
    }

    /// The fingertip radius.
    pub fn radius(&self) -> f64 {
        self.p.radius
    }
}

/// Newton's tolerance on the contact residual, forces relative to the largest contact force
/// and positions relative to the tip radius.
const NEWTON_TOL: f64 = 1e-12;
/// Newton iterations per solve by default.
const NEWTON_ITERATIONS: usize = 40;

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}
