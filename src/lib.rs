//! # softgrasp
//!
//! Displacement-based grasping of deformable objects with two fingers, after the dissertation
//! *Displacement-based grasping of deformable objects* (Iowa State University, 2014).
//!
//! The headless core is split by concept:
//! - [`mesh`]: planar triangle meshes and tetrahedral meshes: validation, quality, generation;
//! - [`fem`]: materials, the element kinds (Tri3 in plane stress, Tet4 in space) behind one
//!   generic assembler, gravity loads and strain-energy densities;
//! - [`solve`]: rigid null space (3 or 6 modes), sparse Cholesky solves, K⁺ and the spectral
//!   reference;
//! - [`calibrate`]: calibration against measurements: point-set matching (Appendix A), E and ν
//!   from pressed cuboids (Appendix B), and fitting ν (and E) to a measured deformation;
//! - [`bem`]: the 2D boundary-element method of §3.3 (Kelvin solution, linear elements);
//! - [`gravity`]: the sag of an object under its weight on fixed supports (2D and 3D);
//! - [`pickup`]: picking a solid off a table with two round fingertips (Chapter 6, Algorithm 2);
//! - [`restore`]: the gravity-free shape of an object observed under gravity (Chapter 7);
//! - [`grasp`]: squeeze grasps with point contacts (Chapter 4): two engines, ρ-squeeze
//!   test, grasp maps, independent segments;
//! - [`contact2d`]: area contact with round fingertips (2D), the event-driven squeeze (Chapter 5);
//! - [`lift`]: the lift set-up and reduced stiffness matrix of §8.2 (supports, fingers, gravity);
//! - [`plan`]: finger paths that lift a ring (Chapter 8): constraints, goal, RRT, shortcuts;
//! - [`thin_ring`]: thin rings as curved beams (8.1) with two DOFs per node;
//! - [`task`]: progress and cancellation of long computations;
//! - [`kinematics`]: Barrett-hand finger kinematics with mounted tips (Appendix C);
//! - [`io`]: mesh and outline files (Gmsh MSH, OBJ, SVG, polyline, VTK);
//! - [`report`]: PNG plots (grasp maps), the snapshot image metric and animated GIFs;
//! - [`scene`]: versioned workbench scenes (JSON);
//! - [`bench`](mod@bench): measured figures for the `softgrasp bench` command;
//! - [`budget`]: the memory budget that refuses oversized dense matrices and meshes;
//! - [`fuzz`]: mutation fuzzing of every loader (`softgrasp bench fuzz`, the in-test suite).
//!
//! `app` (feature `gui`) is the Bevy workbench; the command line lives in the `softgrasp`
//! binary (`src/cli/`). Neither is used by the core.

pub mod bem;
pub mod bench;
pub mod budget;
pub mod calibrate;
pub mod contact2d;
pub mod draw;
pub mod fem;
pub mod fuzz;
pub mod grasp;
pub mod gravity;
pub mod io;
pub mod kinematics;
pub mod lift;
pub mod mesh;
pub mod pickup;
pub mod plan;
pub mod report;
pub mod restore;
pub mod scene;
pub mod solve;
pub mod task;
pub mod thin_ring;

#[cfg(feature = "gui")]
pub mod app;
