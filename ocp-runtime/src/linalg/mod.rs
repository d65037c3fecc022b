//! The dense linear algebra under the solvers: register-blocked products with run-time
//! instruction-set dispatch ([`dense`]), the small kernels of the factorisations and
//! triangular solves ([`kernels`]), the symmetric eigenvalue projection that keeps exact
//! Hessians convex ([`eigen`]), and whole-slice predicates ([`slices`]). Column-major
//! storage with explicit leading dimensions; nothing allocates.

pub(crate) mod dense;
pub(crate) mod eigen;
pub(crate) mod kernels;
mod slices;
#[cfg(test)]
pub(crate) mod test_util;

pub(crate) use slices::{all_finite, bitwise_equal};
