//! The synthetic scene: a layout in the unit cube and a test function with exact derivatives.

use crate::failure::Failure;
use crate::tradeoff_model::Request;
use ksph::multi_index;
use ksph::scene::{self};
use ksph::{MultiIndex, ParticleSet};

pub struct Scene {
    pub dim: usize,
    pub dx: f64,
    pub points: Vec<[f64; 3]>,
    pub coords: Vec<f64>,
    pub particles: ParticleSet,
    pub f: Vec<f64>,
    /// `exact[i][t]`: derivative `derivatives[i]` at target `t`.
    pub derivatives: Vec<MultiIndex>,
    pub exact: Vec<Vec<f64>>,
    /// Distance of each target to the boundary of the unit cube.
    pub to_boundary: Vec<f64>,
}

impl Scene {
    pub fn new(req: &Request, n: usize, seed: u64) -> Result<Scene, Failure> {
        let dim = req.dim;
        let (points, dx) = scene::layout(req.layout, dim, n, seed);
        let count = points.len();
        let coords: Vec<f64> = points.iter().flat_map(|p| p[..dim].to_vec()).collect();
        let particles = ParticleSet::new(dim, &coords)
            .and_then(|p| p.with_volumes(vec![1.0 / count as f64; count]))
            .map_err(|e| Failure(e.to_string()))?;
        let f: Vec<f64> = points.iter().map(|p| req.function.value(p, dim)).collect();
        let derivatives = multi_index::up_to(dim, req.exact_order);
        let exact = derivatives
            .iter()
            .map(|&a| points.iter().map(|p| req.function.derivative(a, p, dim)).collect())
            .collect();
        let to_boundary = points
            .iter()
            .map(|p| p[..dim].iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min))
            .collect();
        Ok(Scene {
            dim,
            dx,
            points,
            coords,
            particles,
            f,
            derivatives,
            exact,
            to_boundary,
        })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }
}
