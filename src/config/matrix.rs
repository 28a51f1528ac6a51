//! Matrices in job files: a number (a multiple of I) or rows, checked for
//! shape and finiteness (used by `simulate` and the order-n engines).

use super::job::ScalarOrMatrix;
use crate::error::{invalid, EtdeError};
use nalgebra::DMatrix;

/// The matrix of `v` as `rows × cols` (a number is a multiple of I when
/// square); `None` if absent and not `default_identity`.
pub(crate) fn matrix(
    v: Option<&ScalarOrMatrix>,
    key: &str,
    rows: usize,
    cols: usize,
    default_identity: bool,
) -> Result<Option<DMatrix<f64>>, EtdeError> {
    let m = match v {
        None if default_identity => return Ok(Some(DMatrix::identity(rows, cols))),
        None => return Ok(None),
        Some(ScalarOrMatrix::Scalar(x)) => {
            if rows != 1 || cols != 1 {
                if rows == cols {
                    DMatrix::identity(rows, cols) * *x
                } else {
                    return Err(invalid(key, x, &format!("a {rows}×{cols} matrix")));
                }
            } else {
                DMatrix::from_element(1, 1, *x)
            }
        }
        Some(ScalarOrMatrix::Matrix(rws)) => {
            if rws.len() != rows || rws.iter().any(|r| r.len() != cols) {
                let shape = format!("{}×{}", rws.len(), rws.first().map(|r| r.len()).unwrap_or(0));
                return Err(invalid(key, format!("a {shape} matrix"), &format!("a {rows}×{cols} matrix")));
            }
            DMatrix::from_fn(rows, cols, |i, j| rws[i][j])
        }
    };
    if let Some(x) = m.iter().find(|x| !x.is_finite()) {
        return Err(invalid(key, x, "finite entries"));
    }
    Ok(Some(m))
}

/// The order n of a square matrix given as rows (1 for a number).
pub(crate) fn order_of(a: &ScalarOrMatrix, key: &str) -> Result<usize, EtdeError> {
    match a {
        ScalarOrMatrix::Scalar(_) => Ok(1),
        ScalarOrMatrix::Matrix(r) => {
            let n = r.len();
            if n == 0 || r.iter().any(|row| row.len() != n) {
                return Err(invalid(
                    key,
                    "a non-square matrix",
                    "a square matrix (every row as long as the number of rows)",
                ));
            }
            Ok(n)
        }
    }
}
