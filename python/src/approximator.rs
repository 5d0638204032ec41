//! `ksph._ksph.Approximator`: a validated particle set and configuration. Each call builds the
//! library's `Approximator` over them (cheap: validation and the kernel's tables) with the
//! derivatives the call asks for, and runs it with the GIL released.

use crate::arrays::{contiguous, field_slices, target_slice};
use crate::errors::{convention_error, error, input_error, value_error};
use crate::output::Columns;
use crate::stencils::NativeStencils;
use crate::threads::Threads;
use ksph::conventions::{self, HConvention, Masses};
use ksph::{
    Approximator, Backend, Config, Fallback, KernelKind, Method, ParticleSet, PeriodicBox, Refinement, Request,
    Smoothing, Support, Vector,
};
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

#[pyclass(frozen, name = "Approximator", module = "ksph._ksph")]
pub struct NativeApproximator {
    particles: ParticleSet,
    /// Every derivative up to the order; a call's `derivs` narrows it.
    config: Config,
    threads: Threads,
    /// Seconds the library spent building and checking the particle set (`ParticleSet::new`
    /// and its `with_…`), for the overhead measurement of the benchmark.
    set_seconds: f64,
}

impl NativeApproximator {
    /// The configuration of one call: the kept derivatives and columns of `derivs`
    /// (comma-separated names, as `ksph approx --derivs`) and the vector fields among the fields,
    /// whose operators `derivs` may ask for (`Request::vector_columns`, as `ksph approx
    /// --vector`).
    fn config(&self, derivs: Option<&str>, vectors: &[Vector]) -> PyResult<Config> {
        let Some(list) = derivs else {
            return Ok(self.config.clone().vectors(vectors.to_vec(), Vec::new()));
        };
        let dim = self.particles.dim();
        let request: Request = list.parse().map_err(|e| error(&e))?;
        let order = request.order_with(Some(self.config.order)).map_err(|e| error(&e))?;
        debug_assert_eq!(order, self.config.order);
        let derivatives = request.derivatives(dim).map_err(|e| error(&e))?;
        let columns = request.columns(dim).map_err(|e| error(&e))?;
        let vector_columns = request.vector_columns(dim).map_err(|e| error(&e))?;
        Ok(self
            .config
            .clone()
            .derivatives(derivatives)
            .columns(columns)
            .vectors(vectors.to_vec(), vector_columns))
    }

    fn approximator(&self, derivs: Option<&str>, vectors: &[Vector]) -> PyResult<Approximator<'_>> {
        Approximator::new(&self.particles, self.config(derivs, vectors)?).map_err(|e| error(&e))
    }

    /// The particles' coordinates, row-major (the targets when none are given).
    fn coordinates(&self) -> Vec<f64> {
        let dim = self.particles.dim();
        let mut out = Vec::with_capacity(dim * self.particles.len());
        for p in self.particles.positions() {
            out.extend_from_slice(&p[..dim]);
        }
        out
    }

    pub fn threads(&self) -> &Threads {
        &self.threads
    }
}

#[pymethods]
impl NativeApproximator {
    #[new]
    #[pyo3(signature = (positions, volumes, smoothing_lengths, kernel, order, h, neighbors, plain, rcond_min, refine, lower_order, threads, amplification=None, lambda_max=None, masses=None, densities=None, convention=None, box_lo=None, box_hi=None, periodic=None, support=None, fast_gauss=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        positions: PyReadonlyArray2<'_, f64>,
        volumes: Option<PyReadonlyArray1<'_, f64>>,
        smoothing_lengths: Option<PyReadonlyArray1<'_, f64>>,
        kernel: &str,
        order: u32,
        h: Option<f64>,
        neighbors: Option<usize>,
        plain: bool,
        rcond_min: Option<f64>,
        refine: &str,
        lower_order: bool,
        threads: Option<usize>,
        amplification: Option<bool>,
        lambda_max: Option<f64>,
        masses: Option<PyReadonlyArray1<'_, f64>>,
        densities: Option<PyReadonlyArray1<'_, f64>>,
        convention: Option<&str>,
        box_lo: Option<Vec<f64>>,
        box_hi: Option<Vec<f64>>,
        periodic: Option<Vec<bool>>,
        support: Option<(f64, f64)>,
        fast_gauss: Option<f64>,
    ) -> PyResult<NativeApproximator> {
        let dim = positions.shape()[1];
        let coords = contiguous("positions", &positions)?;
        let volumes = volumes.as_ref().map(|v| contiguous("volumes", v)).transpose()?;
        let masses = masses.as_ref().map(|v| contiguous("masses", v)).transpose()?;
        let densities = densities.as_ref().map(|v| contiguous("densities", v)).transpose()?;
        let hs = smoothing_lengths
            .as_ref()
            .map(|v| contiguous("smoothing_lengths", v))
            .transpose()?;
        let kind: KernelKind = kernel.parse().map_err(|e| error(&e))?;
        let convention: Option<HConvention> = convention
            .map(|c| c.parse::<HConvention>().map_err(|e| convention_error(&e)))
            .transpose()?;
        let refine = match refine {
            "none" => Refinement::None,
            "system" => Refinement::Compensated,
            "fma" => Refinement::Fma,
            "data" => Refinement::Data,
            other => {
                return Err(value_error(
                    "refine",
                    format!("{other:?} is none of False, True (or 'system'), 'data', 'fma'"),
                ));
            }
        };
        let periodic_box = match (box_lo, box_hi) {
            (Some(lo), Some(hi)) => Some(periodic_box(dim, &lo, &hi, periodic.as_deref())?),
            _ => None,
        };
        // Validation reads every number: without the GIL for large sets.
        let start = Instant::now();
        let particles = py.detach(|| -> PyResult<ParticleSet> {
            let mut set = ParticleSet::new(dim, coords).map_err(|e| error(&e))?;
            if let Some(v) = volumes {
                set = set.with_volumes(v.to_vec()).map_err(|e| error(&e))?;
            }
            if let (Some(m), Some(rho)) = (masses, densities) {
                let v = conventions::volumes(Masses::PerParticle(m), rho).map_err(|e| convention_error(&e))?;
                set = set.with_volumes(v).map_err(|e| error(&e))?;
            }
            if let Some(hs) = hs {
                let hs = match convention {
                    // The codes' conventions (SWIFT's 2σ, GADGET's support radius) as ksph's h.
                    Some(c) => c.to_ksph(hs, kind, dim).map_err(|e| convention_error(&e))?,
                    None => hs.to_vec(),
                };
                set = set.with_smoothing_lengths(hs).map_err(|e| error(&e))?;
            }
            if let Some(b) = periodic_box {
                set = set.with_periodic_box(b).map_err(|e| error(&e))?;
            }
            Ok(set)
        })?;
        let set_seconds = start.elapsed().as_secs_f64();
        let smoothing = match (h, neighbors, hs.is_some()) {
            (Some(h), None, false) => Smoothing::Fixed(h),
            (None, Some(n), false) => Smoothing::Adaptive { neighbours: n },
            (None, None, true) => Smoothing::PerParticle,
            _ => {
                return Err(value_error(
                    "h, neighbors, smoothing_lengths",
                    "give exactly one of them",
                ));
            }
        };
        let method = if plain { Method::PlainSph } else { Method::Corrected };
        let mut config = Config::new(kind, order, smoothing).method(method).refine(refine);
        if let Some(x) = rcond_min {
            config = config.rcond_min(x);
        }
        if lower_order {
            config = config.fallback(Fallback::LowerOrder);
        }
        // `None`: the library's default (on where the path can compute it).
        if let Some(on) = amplification {
            config = config.amplification(on);
        }
        if let Some(x) = lambda_max {
            config = config.lambda_max(x);
        }
        if let Some((growth, max_factor)) = support {
            config = config.support(Support::Adaptive { growth, max_factor });
        }
        if let Some(tolerance) = fast_gauss {
            config = config.backend(Backend::FastGauss { tolerance });
        }
        let native = NativeApproximator {
            particles,
            config,
            threads: Threads::new(threads)?,
            set_seconds,
        };
        native.approximator(None, &[])?;
        Ok(native)
    }

    #[getter]
    fn dim(&self) -> usize {
        self.particles.dim()
    }

    #[getter]
    fn n_particles(&self) -> usize {
        self.particles.len()
    }

    #[getter]
    fn order(&self) -> u32 {
        self.config.order
    }

    #[getter]
    fn kernel(&self) -> &'static str {
        self.config.kernel.name()
    }

    #[getter]
    fn threads_count(&self) -> Option<usize> {
        self.threads.count()
    }

    /// The advice on `h/Δx` when this configuration is below it (`ksph::advice::check`,
    /// docs/stability.md "Recommended h/Δx"), `None` at or above it.
    #[getter]
    fn advice(&self) -> Option<String> {
        ksph::advice::check(&self.particles, &self.config).map(|a| a.to_string())
    }

    /// Seconds the library spent on the particle set (the benchmark's overhead measurement).
    #[getter]
    fn set_seconds(&self) -> f64 {
        self.set_seconds
    }

    /// The derivatives kept for `derivs` (all up to the order for `None`), docs/method.md §6 order.
    #[pyo3(signature = (derivs=None))]
    fn derivatives(&self, derivs: Option<&str>) -> PyResult<Vec<String>> {
        Ok(crate::output::derivative_names(
            &self.approximator(derivs, &[])?.derivatives(),
        ))
    }

    #[pyo3(signature = (derivs=None))]
    fn uses_generated_code(&self, derivs: Option<&str>) -> PyResult<bool> {
        Ok(self.approximator(derivs, &[])?.uses_generated_code())
    }

    /// Evaluates `fields` (one C-contiguous float64 array per field, named `names` in messages) at
    /// `targets` (`(t, dim)`, `None`: the particles); `vectors` groups fields into vector fields
    /// (name, the field of each component in axis order), whose operators `derivs` may ask for.
    #[pyo3(signature = (fields, names, targets=None, derivs=None, vectors=Vec::new()))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        fields: Vec<PyReadonlyArray1<'py, f64>>,
        names: Vec<String>,
        targets: Option<PyReadonlyArray2<'py, f64>>,
        derivs: Option<&str>,
        vectors: Vec<(String, Vec<usize>)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        // The seconds of the library's own work, `Approximator::new` + `evaluate` (what a Rust
        // caller runs, as `studies/pipeline.rs` times it), for the overhead measurement.
        let start = Instant::now();
        let vectors: Vec<Vector> = vectors.iter().map(|(n, c)| Vector::new(n.clone(), c)).collect();
        let approx = self.approximator(derivs, &vectors)?;
        let setup = start.elapsed().as_secs_f64();
        let slices = field_slices(&fields, &names)?;
        let targets = target_slice(&targets, self.particles.dim())?;
        let columns = py.detach(|| {
            self.threads.run(|| {
                let owned;
                let targets = match targets {
                    Some(t) => t,
                    None => {
                        owned = self.coordinates();
                        &owned
                    }
                };
                let start = Instant::now();
                let eval = approx.evaluate(targets, &slices)?;
                let seconds = setup + start.elapsed().as_secs_f64();
                let config = approx.config();
                let dim = approx.particles().dim();
                Ok(Columns::with_vectors(
                    eval,
                    seconds,
                    &config.vectors,
                    &config.vector_columns,
                    dim,
                ))
            })
        });
        columns.map_err(|e| input_error(&e, &names))?.into_dict(py)
    }

    /// Stencil weights at `targets` for the derivatives of `derivs`.
    #[pyo3(signature = (targets=None, derivs=None))]
    fn stencils(
        &self,
        py: Python<'_>,
        targets: Option<PyReadonlyArray2<'_, f64>>,
        derivs: Option<&str>,
    ) -> PyResult<NativeStencils> {
        let approx = self.approximator(derivs, &[])?;
        let targets = target_slice(&targets, self.particles.dim())?;
        let stencils = py.detach(|| {
            self.threads.run(|| match targets {
                Some(t) => approx.stencils(t),
                None => approx.stencils(&self.coordinates()),
            })
        });
        let stencils = stencils.map_err(|e| input_error(&e, &[]))?;
        Ok(NativeStencils::new(
            stencils,
            self.particles.dim(),
            self.threads.clone(),
        ))
    }

    /// The reproduction audit (`ksph::audit`) at `targets` as a dict.
    #[pyo3(signature = (targets=None, degree=None, constant=None))]
    fn audit<'py>(
        &self,
        py: Python<'py>,
        targets: Option<PyReadonlyArray2<'py, f64>>,
        degree: Option<u32>,
        constant: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let approx = self.approximator(None, &[])?;
        let targets = target_slice(&targets, self.particles.dim())?;
        if let Some(c) = constant
            && !(c.is_finite() && c >= 0.0)
        {
            return Err(value_error("constant", format!("{c} must be finite and ≥ 0")));
        }
        let options = ksph::audit::AuditOptions { degree, constant };
        let audit = py.detach(|| {
            self.threads.run(|| match targets {
                Some(t) => ksph::audit::audit(&approx, t, &options),
                None => ksph::audit::audit(&approx, &self.coordinates(), &options),
            })
        });
        let audit = audit.map_err(|e| input_error(&e, &[]))?;
        crate::audit::to_dict(py, &audit)
    }
}

/// The periodic box of `box=(lo, hi)` with `periodic` naming the periodic axes (every axis when
/// `None`): the period of a periodic axis is `hi − lo`, as `ksph approx --periodic --box LO:HI`
/// computes it.
fn periodic_box(dim: usize, lo: &[f64], hi: &[f64], periodic: Option<&[bool]>) -> PyResult<PeriodicBox> {
    const AXES: [char; 3] = ['x', 'y', 'z'];
    if lo.len() != dim || hi.len() != dim {
        return Err(value_error(
            "box",
            format!(
                "the corners have {} and {} coordinates, but the particles are {dim}-D: give (lo, hi) with {dim} each",
                lo.len(),
                hi.len()
            ),
        ));
    }
    let periodic = periodic.map_or_else(|| vec![true; dim], <[bool]>::to_vec);
    if periodic.len() != dim {
        return Err(value_error(
            "periodic",
            format!("{} axes given for {dim}-D particles", periodic.len()),
        ));
    }
    let mut lengths = Vec::with_capacity(dim);
    for i in 0..dim {
        if !periodic[i] {
            lengths.push(None);
            continue;
        }
        if hi[i].is_nan() || lo[i].is_nan() || hi[i] <= lo[i] {
            return Err(value_error(
                "box",
                format!(
                    "the upper corner is not above the lower one along {} ({} ≤ {})",
                    AXES[i], hi[i], lo[i]
                ),
            ));
        }
        lengths.push(Some(hi[i] - lo[i]));
    }
    PeriodicBox::with_open_axes(lo, &lengths).map_err(|e| error(&e))
}
