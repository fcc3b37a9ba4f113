//! Dense kernels shared by the compliance and substructure solvers.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, MatRef, Par};

use super::SolveError;

/// Σ⁻¹ = L₂₂⁻ᵀ L₂₂⁻¹ (lower triangle) from the trailing block L₂₂ of the factor, by faer's dense
/// kernels.
pub(super) fn trailing_inverse(l22: MatRef<'_, f64>, par: Par) -> Result<Mat<f64>, SolveError> {
    let t = l22.nrows();
    let mut sinv = Mat::<f64>::zeros(t, t);
    let req = faer::linalg::cholesky::llt::inverse::inverse_scratch::<f64>(t, par);
    let mut mem = MemBuffer::try_new(req).map_err(|_| SolveError::OutOfMemory {
        bytes: req.size_bytes(),
    })?;
    faer::linalg::cholesky::llt::inverse::inverse(sinv.as_mut(), l22, par, MemStack::new(&mut mem));
    Ok(sinv)
}
