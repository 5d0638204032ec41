//! The checks of an evaluation's inputs, shared by the approximator and [`crate::Stencils`]:
//! the fields and the targets.

use crate::error::Error;
use crate::search::particles::{self, ParticleSet};
use rayon::prelude::*;

/// Every field has one finite value per particle: the first that does not names the field and the
/// particle.
pub(crate) fn check_fields(fields: &[&[f64]], particles: usize) -> Result<(), Error> {
    for (f, field) in fields.iter().enumerate() {
        if field.len() != particles {
            return Err(Error::Length {
                what: format!("field {f}"),
                expected: particles,
                found: field.len(),
            });
        }
        // The first (leftmost, on every worker).
        if let Some(index) = field
            .par_iter()
            .with_min_len(1 << 12)
            .position_first(|v| !v.is_finite())
        {
            return Err(Error::NonFinite {
                what: format!("the value of field {f}"),
                item: "particle",
                index,
                value: field[index],
            });
        }
    }
    Ok(())
}

/// Row-major `n × dim` target coordinates as points, each finite; in a periodic box, the image
/// inside it.
pub(crate) fn target_points(particles: &ParticleSet, targets: &[f64]) -> Result<Vec<[f64; 3]>, Error> {
    let dim = particles.dim();
    if !targets.len().is_multiple_of(dim) {
        return Err(Error::TargetDimension {
            expected: dim,
            found: targets.len() % dim,
        });
    }
    let mut points = particles::points(dim, targets, "target")?;
    if let Some(b) = particles.periodic_box() {
        // A target stands for its images; the searches want the one in the box.
        points
            .par_iter_mut()
            .with_min_len(1 << 12)
            .for_each(|x| b.wrap_point(x));
    }
    Ok(points)
}
