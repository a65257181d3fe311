//! Sparse matrices in Clarabel's compressed-column form ([`CscMatrix`]), built from triplets
//! (row, column, value): [`Triplets`], filled entry by entry or row by row (the clairvoyant
//! bound's program, [`crate::bound`]) or from a dense matrix ([`dense_csc`], the MPC's QP,
//! [`crate::control::mpc`]). Clarabel sorts the triplets by column, then row, and sums repeated
//! entries.

use clarabel::algebra::CscMatrix;
use nalgebra::DMatrix;

/// A sparse matrix under construction, row by row.
#[derive(Debug, Default)]
pub struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    next_row: usize,
}

impl Triplets {
    /// Append the next row: its entries (column, value).
    pub fn row(&mut self, entries: &[(usize, f64)]) {
        for &(j, v) in entries {
            self.rows.push(self.next_row);
            self.cols.push(j);
            self.vals.push(v);
        }
        self.next_row += 1;
    }

    /// Add the entry `v` at (i, j).
    pub fn push(&mut self, i: usize, j: usize, v: f64) {
        self.rows.push(i);
        self.cols.push(j);
        self.vals.push(v);
    }

    /// The m x n matrix in compressed-column form.
    pub fn csc(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

/// A dense matrix in compressed-column form (its upper triangle when `upper`), exact zeros
/// left out.
pub fn dense_csc(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let mut t = Triplets::default();
    for j in 0..cols {
        for i in 0..rows {
            if upper && i > j {
                break;
            }
            let v = m[(i, j)];
            if v != 0.0 {
                t.push(i, j, v);
            }
        }
    }
    t.csc(rows, cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct column scan `dense_csc` replaced in the MPC (the reference).
    fn scan(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
        let (rows, cols) = m.shape();
        let mut colptr = Vec::with_capacity(cols + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..cols {
            for i in 0..rows {
                if upper && i > j {
                    break;
                }
                let v = m[(i, j)];
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(rows, cols, colptr, rowval, nzval)
    }

    /// From a dense matrix (with exact zeros, negative zeros and an empty column), full and
    /// upper: the same matrix as the direct scan, bit for bit.
    #[test]
    fn dense_csc_is_the_column_scan() {
        let m = DMatrix::from_fn(7, 5, |i, j| {
            let x = ((i * 5 + j) as f64 * 0.37).sin();
            if j == 2 || (i + j) % 3 == 0 {
                0.0
            } else if (i + j) % 4 == 0 {
                -0.0
            } else {
                x
            }
        });
        for upper in [false, true] {
            let (a, b) = (dense_csc(&m, upper), scan(&m, upper));
            assert_eq!(a, b, "upper {upper}");
            let bits = |c: &CscMatrix<f64>| c.nzval.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b));
        }
    }

    /// Row by row, entries out of column order: sorted by column, then row.
    #[test]
    fn rows_are_sorted_by_column() {
        let mut t = Triplets::default();
        t.row(&[(2, 1.0), (0, 2.0)]);
        t.row(&[(1, 3.0), (0, 4.0)]);
        t.push(2, 2, 5.0);
        let c = t.csc(3, 3);
        assert_eq!(c.colptr, vec![0, 2, 3, 5]);
        assert_eq!(c.rowval, vec![0, 1, 1, 0, 2]);
        assert_eq!(c.nzval, vec![2.0, 4.0, 3.0, 1.0, 5.0]);
    }
}
