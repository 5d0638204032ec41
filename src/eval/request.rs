//! A request for named derivatives (issue 5): `value`, `gradient`, `hessian`, `laplacian` or a
//! derivative's letters (`x`, `xy`, `yyz`, docs/method.md §6 without the field prefix). It fixes the
//! minimal order (the highest `|α|` asked for), the rows of the system to keep (docs/method.md §5:
//! "keep only the rows `α` the caller asked for") and the output columns.
//!
//! ```
//! use ksph::request::{Column, Request};
//! use ksph::MultiIndex;
//!
//! let r: Request = "gradient, laplacian".parse()?;
//! assert_eq!(r.order(), 2);
//! // In 2-D: rows x, y, xx, yy are kept; the columns are f_x, f_y and f_laplacian.
//! let names: Vec<String> = r.columns(2)?.iter().map(|c| c.name("f")).collect();
//! assert_eq!(names, ["f_x", "f_y", "f_laplacian"]);
//! assert_eq!(r.derivatives(2)?.len(), 4);
//! # Ok::<(), ksph::Error>(())
//! ```

use crate::error::Error;
use crate::eval::approximator::Config;
use crate::eval::evaluation::Evaluation;
use crate::kernel::KernelKind;
use crate::multi_index::{self, MultiIndex};
use crate::search::neighbourhood::Smoothing;
use std::str::FromStr;

/// The valid names, for error messages and help texts.
pub const VALID_NAMES: &str = "value (or f), gradient, hessian, laplacian, or a derivative's letters among x, y, z \
     such as x, y, xy, xxz (also written f_x, f_xy, …)";

/// One item of a request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Quantity {
    /// One derivative `D^α f` (the value for `α = 0`).
    Derivative(MultiIndex),
    /// Every first derivative: `f_x`, `f_y`, `f_z`.
    Gradient,
    /// Every distinct second derivative: `f_xx`, `f_xy`, …, `f_zz` (docs/method.md §6 order).
    Hessian,
    /// `f_xx + f_yy + f_zz`, written as one column `F_laplacian`.
    Laplacian,
}

impl Quantity {
    /// The highest `|α|` it needs.
    pub fn degree(self) -> u32 {
        match self {
            Quantity::Derivative(a) => a.degree(),
            Quantity::Gradient => 1,
            Quantity::Hessian | Quantity::Laplacian => 2,
        }
    }

    /// Its canonical name: `value`, `x`, `xy`, `gradient`, `hessian`, `laplacian`.
    pub fn name(self) -> String {
        match self {
            Quantity::Derivative(a) if a.degree() == 0 => "value".into(),
            Quantity::Derivative(a) => a.letters(),
            Quantity::Gradient => "gradient".into(),
            Quantity::Hessian => "hessian".into(),
            Quantity::Laplacian => "laplacian".into(),
        }
    }

    /// The columns it stands for in `dim` dimensions; an error if it names an axis the
    /// particles do not have (`z` in 2-D).
    fn columns(self, dim: usize) -> Result<Vec<Column>, Error> {
        let of_degree = |n: u32| -> Vec<Column> {
            multi_index::up_to(dim, n)
                .into_iter()
                .filter(move |a| a.degree() == n)
                .map(Column::Derivative)
                .collect()
        };
        Ok(match self {
            Quantity::Derivative(a) => {
                if a.0[dim..].iter().any(|&e| e > 0) {
                    return Err(Error::BadDerivative { name: a.letters(), dim });
                }
                vec![Column::Derivative(a)]
            }
            Quantity::Gradient => of_degree(1),
            Quantity::Hessian => of_degree(2),
            Quantity::Laplacian => vec![Column::Laplacian],
        })
    }
}

impl FromStr for Quantity {
    type Err = Error;

    /// `value` or `f`, `gradient`, `hessian`, `laplacian`, or letters among `x`, `y`, `z`
    /// (`xy`, `f_xy`; the letters may come in any order, `yx` is `xy`).
    fn from_str(s: &str) -> Result<Quantity, Error> {
        let name = s.trim();
        let unknown = || Error::UnknownQuantity {
            name: name.to_string(),
            valid: VALID_NAMES,
        };
        match name {
            "value" | "f" => return Ok(Quantity::Derivative(MultiIndex::ZERO)),
            "gradient" => return Ok(Quantity::Gradient),
            "hessian" => return Ok(Quantity::Hessian),
            "laplacian" => return Ok(Quantity::Laplacian),
            _ => {}
        }
        let letters = name.strip_prefix("f_").unwrap_or(name);
        if letters.is_empty() {
            return Err(unknown());
        }
        MultiIndex::from_letters(letters, 3)
            .map(Quantity::Derivative)
            .map_err(|_| unknown())
    }
}

/// An output column per field: one derivative, or the Laplacian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Column {
    Derivative(MultiIndex),
    /// `Σ_i D^{2e_i} f`, summed in x, y, z order.
    Laplacian,
}

impl Column {
    /// The column's name for field `field`: `rho`, `rho_x`, `rho_xy` (docs/method.md §6), or
    /// `rho_laplacian` (§6 names no Laplacian; the suffix cannot be mistaken for letters).
    pub fn name(self, field: &str) -> String {
        match self {
            Column::Derivative(a) => a.column_name(field),
            Column::Laplacian => format!("{field}_laplacian"),
        }
    }

    /// The derivatives it is made of, in the order they are summed.
    pub fn parts(self, dim: usize) -> Vec<MultiIndex> {
        match self {
            Column::Derivative(a) => vec![a],
            Column::Laplacian => (0..dim)
                .map(|i| {
                    let mut e = [0u8; 3];
                    e[i] = 2;
                    MultiIndex(e)
                })
                .collect(),
        }
    }

    /// The column's number for `field` at `target` of an evaluation in `dim` dimensions, or
    /// `None` if the target failed or a part was not kept. An evaluation made with the column in
    /// [`Config::columns`](crate::Config#structfield.columns) (as [`Request::config`] puts it)
    /// never gives a non-finite sum: the target is `non_finite` instead.
    pub fn value(self, eval: &Evaluation, dim: usize, target: usize, field: usize) -> Option<f64> {
        let mut parts = self.parts(dim).into_iter();
        let first = eval.derivative(target, field, parts.next()?)?;
        parts.try_fold(first, |s, a| Some(s + eval.derivative(target, field, a)?))
    }
}

/// A list of quantities, as parsed from `value,x,y,xx,xy` or `gradient,laplacian`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Request {
    quantities: Vec<Quantity>,
}

impl FromStr for Request {
    type Err = Error;

    /// Comma-separated [`Quantity`] names; blanks around names are ignored, repeats are kept
    /// once. An empty list, or an empty or unknown name, is an error.
    fn from_str(s: &str) -> Result<Request, Error> {
        let quantities = s.split(',').map(str::parse).collect::<Result<Vec<Quantity>, _>>()?;
        Request::new(quantities)
    }
}

impl Request {
    pub fn new(quantities: Vec<Quantity>) -> Result<Request, Error> {
        if quantities.is_empty() {
            return Err(Error::UnknownQuantity {
                name: String::new(),
                valid: VALID_NAMES,
            });
        }
        Ok(Request { quantities })
    }

    pub fn quantities(&self) -> &[Quantity] {
        &self.quantities
    }

    /// The minimal order: the highest `|α|` requested.
    pub fn order(&self) -> u32 {
        self.quantities.iter().map(|q| q.degree()).max().unwrap_or(0)
    }

    /// The quantity that sets [`Request::order`] (the first of the highest degree).
    pub fn highest(&self) -> Quantity {
        let order = self.order();
        *self
            .quantities
            .iter()
            .find(|q| q.degree() == order)
            .expect("a request is not empty")
    }

    /// The order to run at: `given` if there is one and it is high enough (a higher order
    /// buys accuracy, docs/method.md §3), else the minimal order; a `given` order below the
    /// minimal one is an error naming both.
    pub fn order_with(&self, given: Option<u32>) -> Result<u32, Error> {
        let needed = self.order();
        match given {
            Some(order) if order < needed => Err(Error::OrderBelowRequest {
                order,
                needed,
                name: self.highest().name(),
            }),
            Some(order) => Ok(order),
            None => Ok(needed),
        }
    }

    /// The output columns per field: the derivatives in docs/method.md §6 order, each once, then
    /// the Laplacian if it was asked for.
    pub fn columns(&self, dim: usize) -> Result<Vec<Column>, Error> {
        let mut wanted = Vec::new();
        for q in &self.quantities {
            wanted.extend(q.columns(dim)?);
        }
        let mut columns: Vec<Column> = multi_index::up_to(dim, self.order())
            .into_iter()
            .map(Column::Derivative)
            .filter(|c| wanted.contains(c))
            .collect();
        if wanted.contains(&Column::Laplacian) {
            columns.push(Column::Laplacian);
        }
        Ok(columns)
    }

    /// The derivatives to keep (the rows of the system), docs/method.md §6 order, each once: the
    /// columns' parts.
    pub fn derivatives(&self, dim: usize) -> Result<Vec<MultiIndex>, Error> {
        let parts: Vec<MultiIndex> = self.columns(dim)?.into_iter().flat_map(|c| c.parts(dim)).collect();
        Ok(multi_index::up_to(dim, self.order())
            .into_iter()
            .filter(|a| parts.contains(a))
            .collect())
    }

    /// A [`Config`] that keeps only the requested rows, at [`Request::order_with`]`(order)`, and
    /// knows the columns: a target whose Laplacian overflows `f64` is `non_finite`
    /// ([`Config::columns`](crate::Config#structfield.columns)).
    pub fn config(
        &self,
        kernel: KernelKind,
        order: Option<u32>,
        smoothing: Smoothing,
        dim: usize,
    ) -> Result<Config, Error> {
        let order = self.order_with(order)?;
        Ok(Config::new(kernel, order, smoothing)
            .derivatives(self.derivatives(dim)?)
            .columns(self.columns(dim)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(r: &str, dim: usize) -> Vec<String> {
        let r: Request = r.parse().unwrap();
        r.columns(dim).unwrap().iter().map(|c| c.name("f")).collect()
    }

    #[test]
    fn groups_and_letters_in_method_order() {
        assert_eq!(names("gradient", 3), ["f_x", "f_y", "f_z"]);
        assert_eq!(names("hessian", 2), ["f_xx", "f_xy", "f_yy"]);
        assert_eq!(names("yy, x ,value,yx,f_x", 2), ["f", "f_x", "f_xy", "f_yy"]);
        assert_eq!(names("laplacian,xx", 3), ["f_xx", "f_laplacian"]);
        assert_eq!(names("f,gradient", 1), ["f", "f_x"]);
    }

    #[test]
    fn order_is_the_highest_degree_and_a_lower_given_order_is_refused() {
        let r: Request = "x,xxy,gradient".parse().unwrap();
        assert_eq!(r.order(), 3);
        assert_eq!(r.order_with(None), Ok(3));
        assert_eq!(r.order_with(Some(4)), Ok(4));
        let e = r.order_with(Some(2)).unwrap_err();
        assert_eq!(
            e,
            Error::OrderBelowRequest {
                order: 2,
                needed: 3,
                name: "xxy".into()
            }
        );
        assert!(e.to_string().contains("order 2") && e.to_string().contains("order 3"));
        assert_eq!("value".parse::<Request>().unwrap().order(), 0);
    }

    #[test]
    fn laplacian_keeps_the_pure_second_derivatives() {
        let r: Request = "laplacian".parse().unwrap();
        let want: Vec<MultiIndex> = ["xx", "yy", "zz"]
            .iter()
            .map(|l| MultiIndex::from_letters(l, 3).unwrap())
            .collect();
        assert_eq!(r.derivatives(3).unwrap(), want);
        assert_eq!(r.derivatives(2).unwrap(), want[..2]);
    }

    /// `f = 6e307 (x² + y²)` on a lattice: `f_xx = f_yy = 1.2e308` are finite, their sum is not.
    fn huge_quadratic() -> (crate::ParticleSet, Vec<f64>, Vec<f64>, f64) {
        let n = 9;
        let dx = 1.0 / (n - 1) as f64;
        let coords: Vec<f64> = (0..n * n)
            .flat_map(|i| [(i % n) as f64 * dx, (i / n) as f64 * dx])
            .collect();
        let f = coords.chunks(2).map(|p| 6e307 * (p[0] * p[0] + p[1] * p[1])).collect();
        let set = crate::ParticleSet::new(2, &coords)
            .unwrap()
            .with_volumes(vec![dx * dx; n * n])
            .unwrap();
        (set, coords, f, dx)
    }

    #[test]
    fn an_overflowing_laplacian_makes_the_target_non_finite() {
        use crate::{Approximator, Fallback, Status};
        let (set, coords, f, dx) = huge_quadratic();
        let smoothing = Smoothing::Fixed(1.6 * dx);
        let parts: Request = "xx,yy".parse().unwrap();
        let lap: Request = "laplacian".parse().unwrap();
        // The fused pipeline (fixed h, corrected), the per-target path (adaptive h), and with the
        // fallback (which does not retry non_finite targets).
        for (smoothing, fallback) in [
            (smoothing, Fallback::None),
            (Smoothing::Adaptive { neighbours: 20 }, Fallback::None),
            (smoothing, Fallback::LowerOrder),
        ] {
            let run = |r: &Request| {
                let config = r
                    .config(KernelKind::WendlandC4, None, smoothing, 2)
                    .unwrap()
                    .fallback(fallback);
                Approximator::new(&set, config)
                    .unwrap()
                    .evaluate(&coords, &[&f])
                    .unwrap()
            };
            let (pe, le) = (run(&parts), run(&lap));
            for t in 0..pe.len() {
                let row = pe.row(t, 0).expect("the parts are ok");
                assert!(row.iter().all(|v| v.is_finite()) && (row[0] + row[1]).is_infinite());
                assert_eq!(le.status(t), Status::NonFinite, "target {t}");
                assert_eq!(le.rcond(t), pe.rcond(t), "the overflow came after the solve");
                assert_eq!(Column::Laplacian.value(&le, 2, t, 0), None);
                assert_eq!((le.row(t, 0), le.get(t, 0, 0)), (None, None));
            }
        }
        // `Request::config` tells the library of the sum.
        let config = lap.config(KernelKind::WendlandC4, None, smoothing, 2).unwrap();
        assert_eq!(config.columns, Some(vec![Column::Laplacian]));
    }

    #[test]
    fn a_column_whose_parts_are_not_kept_is_refused() {
        use crate::Approximator;
        let (set, ..) = huge_quadratic();
        let xx = MultiIndex::from_letters("xx", 2).unwrap();
        let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(0.2))
            .derivatives(vec![xx])
            .columns(vec![Column::Laplacian]);
        let e = Approximator::new(&set, config).err().expect("yy is not kept");
        assert!(matches!(e, Error::BadDerivative { .. }), "{e}");
        assert!(
            e.to_string().contains("yy") && e.to_string().contains("f_laplacian"),
            "{e}"
        );
        let config = Config::new(KernelKind::WendlandC4, 2, Smoothing::Fixed(0.2)).columns(vec![Column::Laplacian]);
        assert!(
            Approximator::new(&set, config).is_ok(),
            "every derivative is kept by default"
        );
    }

    #[test]
    fn unknown_names_and_axes_outside_the_dimension_are_errors() {
        for bad in ["", "x,,y", "grad", "f_", "xq", "F_x", "value,div"] {
            let e = bad.parse::<Request>().unwrap_err();
            assert!(matches!(e, Error::UnknownQuantity { .. }), "{bad:?}: {e}");
            assert!(e.to_string().contains("gradient, hessian, laplacian"), "{e}");
        }
        let r: Request = "x,z".parse().unwrap();
        assert_eq!(
            r.columns(2),
            Err(Error::BadDerivative {
                name: "z".into(),
                dim: 2
            })
        );
        assert!(r.columns(3).is_ok());
    }
}
