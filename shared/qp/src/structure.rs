//! The fixed structure of a QP: dimensions and which entries may ever be non-zero.
//!
//! ```text
//! minimise   ½ xᵀ P x + qᵀ x
//! subject to A_eq x = b_eq,   A_ineq x ≤ b_ineq,   lo_i ≤ x_i (if bounded),  x_i ≤ hi_i (if bounded)
//! ```
//!
//! A controller describes the pattern once (e.g. "the q̈ block of P is dense, the rest
//! diagonal"); every entry marked here stays in the sparse matrices even while its value
//! is zero, so that per-cycle updates never change the sparsity.

use thiserror::Error;

/// A dense boolean pattern of a `rows × cols` matrix (`true` = may be non-zero).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DensePattern {
    rows: usize,
    cols: usize,
    /// Row-major.
    mask: Vec<bool>,
}

impl DensePattern {
    /// All entries structurally non-zero.
    pub fn full(rows: usize, cols: usize) -> Self {
        Self::from_fn(rows, cols, |_, _| true)
    }
    /// No entry structurally non-zero.
    pub fn empty(rows: usize, cols: usize) -> Self {
        Self::from_fn(rows, cols, |_, _| false)
    }
    /// Only the diagonal of an n × n matrix.
    pub fn diagonal(n: usize) -> Self {
        Self::from_fn(n, n, |i, j| i == j)
    }
    /// Entry (i, j) is structural when `f(i, j)` is true.
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> bool) -> Self {
        let mut mask = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                mask.push(f(i, j));
            }
        }
        Self { rows, cols, mask }
    }
    /// Marks (i, j) as structural as well (ignored when out of range).
    pub fn with(mut self, i: usize, j: usize) -> Self {
        if i < self.rows && j < self.cols {
            self.mask[i * self.cols + j] = true;
        }
        self
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Whether (i, j) is structural (false when out of range).
    pub fn get(&self, i: usize, j: usize) -> bool {
        i < self.rows && j < self.cols && self.mask[i * self.cols + j]
    }
}

/// The fixed structure of a QP (see the module docs for the problem form).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QpStructure {
    /// Number of decision variables n.
    pub n: usize,
    /// Pattern of P (n × n). Only the upper triangle is used; an entry below the diagonal
    /// marks its mirror (j, i) instead, so a symmetric pattern may be passed as is.
    pub p: DensePattern,
    /// Pattern of A_eq (m_eq × n).
    pub a_eq: DensePattern,
    /// Pattern of A_ineq (m_ineq × n).
    pub a_ineq: DensePattern,
    /// Per variable: has a lower bound `lo_i ≤ x_i` (length n).
    pub lower_bounded: Vec<bool>,
    /// Per variable: has an upper bound `x_i ≤ hi_i` (length n).
    pub upper_bounded: Vec<bool>,
}

/// Why a QP structure was rejected.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum QpStructureError {
    /// n = 0.
    #[error("QP structure needs at least one variable (n = 0)")]
    NoVariables,
    /// A pattern or bound list has the wrong shape.
    #[error("QP structure: {what} is {got_rows} × {got_cols}, expected {want_rows} × {want_cols}")]
    Shape {
        /// Which part ("P", "A_eq", "A_ineq", "lower_bounded", "upper_bounded").
        what: &'static str,
        /// Rows given.
        got_rows: usize,
        /// Columns given.
        got_cols: usize,
        /// Rows expected.
        want_rows: usize,
        /// Columns expected.
        want_cols: usize,
    },
}

impl QpStructure {
    /// A structure with no constraints and no bounds, P pattern `p`.
    pub fn unconstrained(p: DensePattern) -> Self {
        let n = p.rows();
        Self {
            n,
            p,
            a_eq: DensePattern::empty(0, n),
            a_ineq: DensePattern::empty(0, n),
            lower_bounded: vec![false; n],
            upper_bounded: vec![false; n],
        }
    }

    /// Number of equality rows.
    pub fn m_eq(&self) -> usize {
        self.a_eq.rows()
    }
    /// Number of general inequality rows (box bounds not included).
    pub fn m_ineq(&self) -> usize {
        self.a_ineq.rows()
    }

    /// Checks every shape against n.
    pub fn validate(&self) -> Result<(), QpStructureError> {
        let n = self.n;
        if n == 0 {
            return Err(QpStructureError::NoVariables);
        }
        let check = |what, rows, cols, want_rows| {
            if rows != want_rows || cols != n {
                Err(QpStructureError::Shape {
                    what,
                    got_rows: rows,
                    got_cols: cols,
                    want_rows,
                    want_cols: n,
                })
            } else {
                Ok(())
            }
        };
        check("P", self.p.rows(), self.p.cols(), n)?;
        check("A_eq", self.a_eq.rows(), self.a_eq.cols(), self.a_eq.rows())?;
        check(
            "A_ineq",
            self.a_ineq.rows(),
            self.a_ineq.cols(),
            self.a_ineq.rows(),
        )?;
        check("lower_bounded", 1, self.lower_bounded.len(), 1)?;
        check("upper_bounded", 1, self.upper_bounded.len(), 1)?;
        Ok(())
    }
}
