//! The messages that change the workbench's state.

use std::path::PathBuf;

use bevy::prelude::*;
use nalgebra::Point2;

use crate::fem::{Material, SolidMaterial};
use crate::grasp::EngineKind;
use crate::scene::{ClipPlane, ColorMode, FingerContact, PlanTarget};

/// Requests the workbench acts on (the UI and tests send them; nothing else mutates the state).
#[derive(Message, Debug, Clone, PartialEq)]
pub enum WorkbenchCommand {
    /// Open a scene (`.json`) or a mesh/outline file.
    Open(PathBuf),
    /// Save the scene as JSON.
    SaveScene(PathBuf),
    /// Place the next finger at the boundary node nearest to a point of the (undeformed) plane.
    PlaceAt(Point2<f64>),
    /// Place the next finger on a boundary node (a click on the drawn boundary).
    PlaceNode(usize),
    /// Put finger 0 (still) or 1 (moving) on a boundary node (dragging).
    SetFinger {
        which: usize,
        node: usize,
    },
    /// Exchange the still and the moving finger.
    SwapFingers,
    SetMu(f64),
    SetRho(f64),
    SetMaterial(Material),
    SetEngine(EngineKind),
    /// Current depth as a fraction of ρ.
    SetDepth(f64),
    SetPlaying(bool),
    /// Point contacts (Chapter 4) or round fingertips with area contact (Chapter 5).
    SetFingerContact(FingerContact),
    /// Fingertip radius (m) for area contact.
    SetRadius(f64),
    SetColor(ColorMode),
    SetScale(f64),
    SetShowEdges(bool),
    SetShowMap(bool),
    HoverCell(Option<(usize, usize)>),
    /// Use the placement of a map cell.
    PickCell(usize, usize),
    /// Enter the planning mode (Chapter 8) and plan the lift of the ring or of this solid.
    StartPlanning(PlanTarget),
    /// Re-plan with another RRT seed / sampling.
    SetPlanSeed(u64),
    SetPlanBiased(bool),
    /// Execution point along the planned path, as a fraction in [0, 1].
    SetPlanT(f64),
    SetPlanPlaying(bool),
    ExitPlanning,
    /// Stop the map computation (and planning) and hide the map.
    CancelTasks,
    DismissError,
    /// Open the surface that failed again, with the graded mesher (the banner's button).
    OpenGraded,
    /// E, ν and density of the solid (re-solves its sag in the background).
    SetSolidMaterial(SolidMaterial),
    /// Read the solid's file in this unit and with this up axis, a surface meshed by this
    /// mesher (opened anew).
    SetSolidPlacement {
        unit: crate::mesh::placement::Unit,
        up: crate::mesh::placement::UpAxis,
        mesher: crate::mesh::SurfaceMesher,
    },
    /// Drawn sag of the solid = this × its true size.
    SetExaggeration(f64),
    /// Pick a surface node of the solid (a click on its drawn surface).
    PickSolidNode(usize),
    /// Move the solid's picked point `index` (oldest first) to surface node `node`.
    MoveSolidPick {
        index: usize,
        node: usize,
    },
    /// Cut the solid open with this clipping plane (None: draw it whole).
    SetClip(Option<ClipPlane>),
    /// Read measured outline points (CSV x,y) and align them to the squeeze shown.
    LoadMeasurement(PathBuf),
    /// Drop the measurement and its fit.
    ClearMeasurement,
    /// Fit ν to the measurement in the background (as `softgrasp fit-material`).
    FitPoisson,
    /// Put the fitted ν into the scene's material.
    ApplyFittedPoisson,
}
