//! A request for named derivatives (issue 5): `value`, `gradient`, `hessian`, `laplacian` or a
//! derivative's letters (`x`, `xy`, `yyz`, docs/method.md §6 without the field prefix), and the
//! operators on vector fields (issue 12, docs/method.md §11): `divergence`, `curl` (the scalar
//! vorticity in 2-D), `gradient-tensor` and `strain-rate`, each a sum of first derivatives of
//! the components. It fixes the minimal order (the highest `|α|` asked for), the rows of the
//! system to keep (docs/method.md §5: "keep only the rows `α` the caller asked for") and the
//! output columns: [`Column`]s per field, [`VectorColumn`]s per [`Vector`].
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
use crate::eval::evaluation::Evaluation;
use crate::multi_index::{self, MultiIndex};
use rayon::prelude::*;
use std::str::FromStr;

/// The valid names, for error messages and help texts.
pub const VALID_NAMES: &str = "value (or f), gradient, hessian, laplacian, or a derivative's letters among x, y, z \
     such as x, y, xy, xxz (also written f_x, f_xy, …); for vector fields divergence, curl (or vorticity), \
     gradient-tensor, strain-rate";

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
    /// Of a vector field `u`: `Σ_i ∂u_i/∂x_i`, one column `U_divergence`.
    Divergence,
    /// Of a vector field: `∇ × u`, columns `U_curl_x`, `U_curl_y`, `U_curl_z` in 3-D; in 2-D the
    /// scalar vorticity `∂u_y/∂x − ∂u_x/∂y`, one column `U_curl`. Not defined in 1-D.
    Curl,
    /// Of a vector field: the gradient tensor `G_ij = ∂u_i/∂x_j` (the velocity gradient), columns
    /// `U_grad_xx`, `U_grad_xy`, … row by row.
    GradientTensor,
    /// Of a vector field: the symmetric part of the gradient tensor, `(G_ij + G_ji)/2` for
    /// `i ≤ j` (the strain-rate tensor of a velocity), columns `U_strain_xx`, `U_strain_xy`, ….
    StrainRate,
}

impl Quantity {
    /// The highest `|α|` it needs.
    pub fn degree(self) -> u32 {
        match self {
            Quantity::Derivative(a) => a.degree(),
            Quantity::Gradient
            | Quantity::Divergence
            | Quantity::Curl
            | Quantity::GradientTensor
            | Quantity::StrainRate => 1,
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
            Quantity::Divergence => "divergence".into(),
            Quantity::Curl => "curl".into(),
            Quantity::GradientTensor => "gradient-tensor".into(),
            Quantity::StrainRate => "strain-rate".into(),
        }
    }

    /// Whether it is an operator on vector fields ([`VectorColumn`]s, no per-field column).
    pub fn is_vector_operator(self) -> bool {
        matches!(
            self,
            Quantity::Divergence | Quantity::Curl | Quantity::GradientTensor | Quantity::StrainRate
        )
    }

    /// The vector columns it stands for in `dim` dimensions (none for a per-field quantity).
    fn vector_columns(self, dim: usize) -> Result<Vec<VectorColumn>, Error> {
        let pairs = |upper: bool| -> Vec<(usize, usize)> {
            (0..dim)
                .flat_map(|i| (0..dim).map(move |j| (i, j)))
                .filter(|&(i, j)| !upper || i <= j)
                .collect()
        };
        Ok(match self {
            Quantity::Divergence => vec![VectorColumn::Divergence],
            Quantity::Curl => match dim {
                3 => (0..3).map(VectorColumn::Curl).collect(),
                2 => vec![VectorColumn::Curl(2)],
                _ => return Err(Error::CurlDimension { dim }),
            },
            Quantity::GradientTensor => pairs(false)
                .into_iter()
                .map(|(i, j)| VectorColumn::Gradient(i, j))
                .collect(),
            Quantity::StrainRate => pairs(true)
                .into_iter()
                .map(|(i, j)| VectorColumn::StrainRate(i, j))
                .collect(),
            _ => Vec::new(),
        })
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
            // Vector operators have columns per vector, not per field.
            _ => Vec::new(),
        })
    }
}

impl FromStr for Quantity {
    type Err = Error;

    /// `value` or `f`, `gradient`, `hessian`, `laplacian`, or letters among `x`, `y`, `z`
    /// (`xy`, `f_xy`; the letters may come in any order, `yx` is `xy`); `divergence`, `curl`
    /// (or `vorticity`), `gradient-tensor`, `strain-rate`.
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
            "divergence" => return Ok(Quantity::Divergence),
            "curl" | "vorticity" => return Ok(Quantity::Curl),
            "gradient-tensor" => return Ok(Quantity::GradientTensor),
            "strain-rate" => return Ok(Quantity::StrainRate),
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
        let parts = self.part_indices(eval, dim)?;
        let (&first, rest) = parts.split_first()?;
        Self::sum_at(eval, target, field, first, rest)
    }

    /// The error estimate of [`Column::value`] (docs/method.md §12): the sum of its parts'
    /// [`Evaluation::error_estimate`]s, or `None` where a part has none.
    pub fn error_estimate(self, eval: &Evaluation, dim: usize, target: usize, field: usize) -> Option<f64> {
        Self::estimate_at(eval, target, field, &self.part_indices(eval, dim)?)
    }

    /// [`Column::value`] at every target of `eval`, NaN where it is `None`: the parts are
    /// looked up once for all targets, and the targets run on the rayon pool (each sum alone, so
    /// the same bits on any number of threads).
    pub fn values(self, eval: &Evaluation, dim: usize, field: usize) -> Vec<f64> {
        let parts = self.part_indices(eval, dim).unwrap_or_default();
        let Some((&first, rest)) = parts.split_first() else {
            return vec![f64::NAN; eval.len()];
        };
        (0..eval.len())
            .into_par_iter()
            .map(|t| Self::sum_at(eval, t, field, first, rest).unwrap_or(f64::NAN))
            .collect()
    }

    /// [`Column::error_estimate`] at every target of `eval`, NaN where it is `None` (as
    /// [`Column::values`]).
    pub fn error_estimates(self, eval: &Evaluation, dim: usize, field: usize) -> Vec<f64> {
        let Some(parts) = self.part_indices(eval, dim) else {
            return vec![f64::NAN; eval.len()];
        };
        (0..eval.len())
            .into_par_iter()
            .map(|t| Self::estimate_at(eval, t, field, &parts).unwrap_or(f64::NAN))
            .collect()
    }

    /// The positions of the parts among the evaluation's derivatives, or `None` if one was not
    /// kept.
    fn part_indices(self, eval: &Evaluation, dim: usize) -> Option<Vec<usize>> {
        let kept = eval.derivatives();
        self.parts(dim)
            .into_iter()
            .map(|a| kept.iter().position(|&k| k == a))
            .collect()
    }

    fn sum_at(eval: &Evaluation, target: usize, field: usize, first: usize, rest: &[usize]) -> Option<f64> {
        let v = eval.get(target, field, first)?;
        rest.iter().try_fold(v, |s, &i| Some(s + eval.get(target, field, i)?))
    }

    fn estimate_at(eval: &Evaluation, target: usize, field: usize, parts: &[usize]) -> Option<f64> {
        parts
            .iter()
            .try_fold(0.0, |s, &i| Some(s + eval.error_estimate(target, field, i)?))
    }
}

/// A vector field: `dim` of the fields passed to one evaluation, its components along x, y, z
/// in that order (docs/method.md §11). The components are ordinary fields: each has its own
/// derivatives, and they share each target's factored system.
///
/// ```
/// use ksph::{Vector, VectorColumn};
/// // Fields 1 and 2 of an evaluation (say `rho, u, v`) are the velocity.
/// let vel = Vector::new("vel", &[1, 2]);
/// assert_eq!(VectorColumn::Curl(2).name(vel.name(), 2), "vel_curl");
/// assert_eq!(VectorColumn::Gradient(0, 1).name(vel.name(), 2), "vel_grad_xy");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Vector {
    name: String,
    components: Vec<usize>,
}

impl Vector {
    /// The vector `name` whose component along axis `i` is field `components[i]`.
    pub fn new(name: impl Into<String>, components: &[usize]) -> Vector {
        Vector {
            name: name.into(),
            components: components.to_vec(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The field of each component, in axis order.
    pub fn components(&self) -> &[usize] {
        &self.components
    }

    /// One component per axis, no field twice, and (when the count is known) every component
    /// among the `fields` given.
    pub(crate) fn check(&self, dim: usize, fields: Option<usize>) -> Result<(), Error> {
        let bad = |what: String| Error::BadVector {
            name: self.name.clone(),
            what,
        };
        if self.components.len() != dim {
            let n = self.components.len();
            return Err(bad(format!(
                "it has {n} component{}, but a vector in {dim}-D has {dim} (one per axis)",
                if n == 1 { "" } else { "s" }
            )));
        }
        for (i, &c) in self.components.iter().enumerate() {
            if let Some(first) = self.components[..i].iter().position(|&o| o == c) {
                return Err(bad(format!(
                    "field {c} is its component along {} and along {}",
                    AXES[first], AXES[i]
                )));
            }
            if let Some(n) = fields
                && c >= n
            {
                return Err(bad(format!(
                    "its component along {} is field {c}, but {n} field{} given",
                    AXES[i],
                    if n == 1 { " was" } else { "s were" }
                )));
            }
        }
        Ok(())
    }
}

/// The axis letters.
const AXES: [char; 3] = ['x', 'y', 'z'];

/// An output column per vector field: a sum of first derivatives of its components
/// ([`VectorColumn::terms`]), docs/method.md §11.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum VectorColumn {
    /// `Σ_i ∂u_i/∂x_i`.
    Divergence,
    /// Component `a` of `∇ × u` in 3-D (`(∂u_z/∂y − ∂u_y/∂z, ∂u_x/∂z − ∂u_z/∂x, ∂u_y/∂x − ∂u_x/∂y)`);
    /// in 2-D only `Curl(2)`, the scalar vorticity `∂u_y/∂x − ∂u_x/∂y`.
    Curl(usize),
    /// `G_ij = ∂u_i/∂x_j`.
    Gradient(usize, usize),
    /// `(G_ij + G_ji)/2`, for `i ≤ j`.
    StrainRate(usize, usize),
}

impl VectorColumn {
    /// The column's name for the vector `vector`: `vel_divergence`, `vel_curl` (2-D),
    /// `vel_curl_x` (3-D), `vel_grad_xy` (`∂vel_x/∂y`), `vel_strain_xy`.
    pub fn name(self, vector: &str, dim: usize) -> String {
        match self {
            VectorColumn::Divergence => format!("{vector}_divergence"),
            VectorColumn::Curl(_) if dim == 2 => format!("{vector}_curl"),
            VectorColumn::Curl(a) => format!("{vector}_curl_{}", AXES[a.min(2)]),
            VectorColumn::Gradient(i, j) => format!("{vector}_grad_{}{}", AXES[i.min(2)], AXES[j.min(2)]),
            VectorColumn::StrainRate(i, j) => format!("{vector}_strain_{}{}", AXES[i.min(2)], AXES[j.min(2)]),
        }
    }

    /// Whether it exists in `dim` dimensions: axes below `dim`, the curl's as in
    /// [`VectorColumn::Curl`], the strain rate's with `i ≤ j`.
    pub(crate) fn check(self, dim: usize) -> Result<(), Error> {
        let ok = match self {
            VectorColumn::Divergence => true,
            VectorColumn::Curl(a) => match dim {
                1 => return Err(Error::CurlDimension { dim }),
                2 => a == 2,
                _ => a < 3,
            },
            VectorColumn::Gradient(i, j) => i < dim && j < dim,
            VectorColumn::StrainRate(i, j) => i <= j && j < dim,
        };
        if ok {
            Ok(())
        } else {
            Err(Error::BadDerivative {
                name: format!("{self:?} (no such vector column)"),
                dim,
            })
        }
    }

    /// The terms `(component, α, coefficient)` it sums, in the order they are summed:
    /// `Σ c · D^α u_component`. Coefficients are ±1 or ½, so each product is exact.
    pub fn terms(self, dim: usize) -> Vec<(usize, MultiIndex, f64)> {
        let e = |i: usize| {
            let mut a = [0u8; 3];
            a[i] = 1;
            MultiIndex(a)
        };
        match self {
            VectorColumn::Divergence => (0..dim).map(|i| (i, e(i), 1.0)).collect(),
            VectorColumn::Curl(a) => {
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                vec![(c, e(b), 1.0), (b, e(c), -1.0)]
            }
            VectorColumn::Gradient(i, j) => vec![(i, e(j), 1.0)],
            VectorColumn::StrainRate(i, j) if i == j => vec![(i, e(i), 1.0)],
            VectorColumn::StrainRate(i, j) => vec![(i, e(j), 0.5), (j, e(i), 0.5)],
        }
    }

    /// The request name of the operator it belongs to: `divergence`, `curl`, ….
    pub fn operator(self) -> &'static str {
        match self {
            VectorColumn::Divergence => "divergence",
            VectorColumn::Curl(_) => "curl",
            VectorColumn::Gradient(..) => "gradient-tensor",
            VectorColumn::StrainRate(..) => "strain-rate",
        }
    }

    /// The sum as computed, in [`VectorColumn::terms`] order; `None` if the target failed or a
    /// term is not available.
    pub(crate) fn sum(self, eval: &Evaluation, dim: usize, target: usize, vector: &Vector) -> Option<f64> {
        let term = |&(c, alpha, coefficient): &(usize, MultiIndex, f64)| {
            let field = *vector.components.get(c)?;
            // A component beyond the evaluation's fields has no number (not another's).
            if field >= eval.n_fields() || target >= eval.len() {
                return None;
            }
            Some(coefficient * eval.derivative(target, field, alpha)?)
        };
        let terms = self.terms(dim);
        let (first, rest) = terms.split_first()?;
        rest.iter().try_fold(term(first)?, |s, t| Some(s + term(t)?))
    }

    /// The column's number for `vector` at `target` of an evaluation in `dim` dimensions, or
    /// `None` if the target failed, a term was not kept, a component is not among the
    /// evaluation's fields or the sum is not finite (an evaluation
    /// made with the column in [`Config::vector_columns`](crate::Config#structfield.vector_columns)
    /// has no such target: it is `non_finite` instead).
    pub fn value(self, eval: &Evaluation, dim: usize, target: usize, vector: &Vector) -> Option<f64> {
        self.sum(eval, dim, target, vector).filter(|v| v.is_finite())
    }

    /// The error estimate of [`VectorColumn::value`] (docs/method.md §12): `Σ |coefficient|` times
    /// each term's [`Evaluation::error_estimate`], or `None` where a term has none.
    pub fn error_estimate(self, eval: &Evaluation, dim: usize, target: usize, vector: &Vector) -> Option<f64> {
        self.terms(dim).into_iter().try_fold(0.0, |s, (c, alpha, coefficient)| {
            let field = *vector.components.get(c)?;
            if field >= eval.n_fields() || target >= eval.len() {
                return None;
            }
            Some(s + coefficient.abs() * eval.derivative_error_estimate(target, field, alpha)?)
        })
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

    /// The columns per vector field: divergence, then the curl, the gradient tensor and the
    /// strain rate, each once, whatever the order asked in (empty without a vector operator).
    pub fn vector_columns(&self, dim: usize) -> Result<Vec<VectorColumn>, Error> {
        let mut columns = Vec::new();
        for q in [
            Quantity::Divergence,
            Quantity::Curl,
            Quantity::GradientTensor,
            Quantity::StrainRate,
        ] {
            if self.quantities.contains(&q) {
                columns.extend(q.vector_columns(dim)?);
            }
        }
        Ok(columns)
    }

    /// The first vector operator asked for, if any.
    pub fn vector_operator(&self) -> Option<Quantity> {
        self.quantities.iter().copied().find(|q| q.is_vector_operator())
    }

    /// The derivatives to keep (the rows of the system), docs/method.md §6 order, each once: the
    /// columns' parts and the vector columns' terms.
    pub fn derivatives(&self, dim: usize) -> Result<Vec<MultiIndex>, Error> {
        let mut parts: Vec<MultiIndex> = self.columns(dim)?.into_iter().flat_map(|c| c.parts(dim)).collect();
        for column in self.vector_columns(dim)? {
            parts.extend(column.terms(dim).into_iter().map(|(_, alpha, _)| alpha));
        }
        Ok(multi_index::up_to(dim, self.order())
            .into_iter()
            .filter(|a| parts.contains(a))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::config::Config;
    use crate::kernel::KernelKind;
    use crate::search::neighbourhood::Smoothing;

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
