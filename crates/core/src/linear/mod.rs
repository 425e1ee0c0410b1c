//! The linear algebra of implicit Euler's solve (seed part 9), on vectors of 3-vectors (one
//! per free particle) and 3x3 blocks, free of any integrator:
//!
//! - [`operator`]: the system applied spring by spring ([`operator::SpringOperator`]), the
//!   block-sparse matrices of the coarse levels ([`operator::Bsr`]), the [`operator::BlockOp`]
//!   trait over both;
//! - [`cg`]: preconditioned conjugate gradients and block Jacobi;
//! - [`multigrid`]: smoothed-aggregation algebraic multigrid, a preconditioner of [`cg`];
//! - [`cholesky`]: faer's sparse `L L^T` for the direct solves.
//!
//! Every product writes each output from one task summing in a fixed order, and every dot
//! product is sequential: the results do not depend on the thread count.

pub(crate) mod cg;
pub(crate) mod cholesky;
pub(crate) mod multigrid;
pub(crate) mod operator;
