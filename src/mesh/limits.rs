//! Size limits of the meshers: requests whose estimated output exceeds them are refused before
//! anything is allocated.

use super::tet_error::TetMeshError;

/// Largest number of tetrahedra a built-in mesher produces; requests beyond it are refused
/// with [`TetMeshError::TooLarge`] before anything is allocated.
pub const MAX_TETS: u64 = 5_000_000;

/// Refuses an estimated element count above [`MAX_TETS`].
pub(crate) fn check_count(what: &'static str, estimate: f64) -> Result<(), TetMeshError> {
    check_estimate(what, estimate, MAX_TETS)
}

/// Refuses an estimated count of `what` above `limit` (a NaN estimate included).
pub(crate) fn check_estimate(what: &'static str, estimate: f64, limit: u64) -> Result<(), TetMeshError> {
    if estimate.is_nan() || estimate > limit as f64 {
        return Err(TetMeshError::TooLarge {
            what,
            count: if estimate.is_finite() {
                estimate as u64
            } else {
                u64::MAX
            },
            limit,
        });
    }
    Ok(())
}
