//! The contact wrench cone in face form: the wrenches some non-negative combination of the
//! friction pyramids' edges produces, W = {G F-hat Lambda : Lambda >= 0} = {w : H w <= 0}.
//!
//! The edges' wrenches v_j (the columns of G F-hat, 6 x k n_c) span W; its facets are the
//! extreme rays of the dual cone {h : v_j . h <= 0 for all j}, which the double-description
//! method (Motzkin et al. 1953; Fukuda and Prodon 1996) enumerates: start from the
//! simplicial cone of six independent inequalities, add the others one at a time, keep the
//! rays on the feasible side and join every adjacent pair across the new hyperplane
//! (combinatorial adjacency: no third ray is tight on all the inequalities the pair shares).
//! Computed once per contact model; each facet row h is scaled to unit norm, so h . w is the
//! distance (in wrench units) of w from that face, negative inside.

use nalgebra::{DMatrix, Vector6};

/// Why the cone's faces could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConeError {
    /// The generators do not span all six wrench directions (the cone has no interior).
    #[error("the contact wrench cone is not full-dimensional: its {count} edge wrenches have rank {rank} < 6")]
    NotFullDimensional {
        /// Number of generators.
        count: usize,
        /// Their rank.
        rank: usize,
    },
    /// More faces than the controller's OCP has contact rows for.
    #[error("the contact wrench cone has {count} faces; the controller's OCP has rows for {max}")]
    TooManyFaces {
        /// Number of faces.
        count: usize,
        /// Rows available.
        max: usize,
    },
    /// A tilt bound outside [0, 90) degrees ([`super::ContactCondition::Tilting`]).
    #[error("the tray's tilt bound must be in [0, 90) degrees, got {degrees}")]
    TiltOutOfRange {
        /// The tilt given (deg).
        degrees: f64,
    },
    /// The minimum-norm rows asked for with pyramids of other than four edges: they are
    /// the 16 coefficients of the four-edge pyramids' distribution.
    #[error("the minimum-norm contact rows are the four-edge pyramids' Lambda; {edges}-edge pyramids need the null-space contact forces")]
    MinimumNormEdges {
        /// The edges asked for.
        edges: usize,
    },
    /// More generators than the enumeration's bit sets hold.
    #[error("{count} edge wrenches; at most 128 are supported (k n_c <= 128)")]
    TooManyGenerators {
        /// Number of generators.
        count: usize,
    },
}

/// The faces H w <= 0 of the cone spanned by a set of wrenches.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchCone {
    facets: Vec<Vector6<f64>>,
}

struct Ray {
    v: Vector6<f64>,
    /// Bit j set when inequality j (a generator) is tight at the ray.
    tight: u128,
}

impl WrenchCone {
    /// The faces of cone(`generators`) (the columns of G F-hat for a contact model).
    /// Allocates the result and the enumeration's ray list; for the paper's 16 edges it has
    /// a few dozen rays at most.
    pub fn from_generators(generators: &[Vector6<f64>]) -> Result<Self, ConeError> {
        let m = generators.len();
        if m > 128 {
            return Err(ConeError::TooManyGenerators { count: m });
        }
        let rows: Vec<Vector6<f64>> = generators
            .iter()
            .map(|g| g / g.norm().max(f64::MIN_POSITIVE))
            .collect();
        // Six independent rows, greedily by Gram-Schmidt.
        let mut basis: Vec<Vector6<f64>> = Vec::new();
        let mut chosen = Vec::new();
        for (j, r) in rows.iter().enumerate() {
            let mut v = *r;
            for b in &basis {
                v -= b * b.dot(&v);
            }
            if v.norm() > 1e-8 {
                basis.push(v / v.norm());
                chosen.push(j);
                if chosen.len() == 6 {
                    break;
                }
            }
        }
        if chosen.len() < 6 {
            return Err(ConeError::NotFullDimensional {
                count: m,
                rank: chosen.len(),
            });
        }
        let b = DMatrix::from_fn(6, 6, |i, k| rows[chosen[i]][k]);
        let inv = b
            .try_inverse()
            .ok_or(ConeError::NotFullDimensional { count: m, rank: 5 })?;
        let mut processed: u128 = 0;
        for &j in &chosen {
            processed |= 1 << j;
        }
        let mut rays: Vec<Ray> = (0..6)
            .map(|k| {
                let v = -Vector6::from_fn(|i, _| inv[(i, k)]);
                let v = v / v.norm();
                let mut tight = 0;
                for (i, &j) in chosen.iter().enumerate() {
                    if i != k {
                        tight |= 1 << j;
                    }
                }
                Ray { v, tight }
            })
            .collect();
        const EPS: f64 = 1e-10;
        for (j, a) in rows.iter().enumerate() {
            if processed & (1 << j) != 0 {
                continue;
            }
            let vals: Vec<f64> = rays.iter().map(|r| a.dot(&r.v)).collect();
            let mut next: Vec<Ray> = Vec::with_capacity(rays.len());
            for (r, &val) in rays.iter().zip(&vals) {
                if val <= EPS {
                    let tight = if val >= -EPS {
                        r.tight | (1 << j)
                    } else {
                        r.tight
                    };
                    next.push(Ray { v: r.v, tight });
                }
            }
            for (p, &vp) in rays.iter().zip(&vals) {
                if vp <= EPS {
                    continue;
                }
                for (n, &vn) in rays.iter().zip(&vals) {
                    if vn >= -EPS {
                        continue;
                    }
                    let common = p.tight & n.tight;
                    if common.count_ones() < 4 {
                        continue;
                    }
                    let blocked = rays.iter().any(|r| {
                        !std::ptr::eq(r, p) && !std::ptr::eq(r, n) && r.tight & common == common
                    });
                    if blocked {
                        continue;
                    }
                    let v = n.v * vp - p.v * vn;
                    let norm = v.norm();
                    if norm > 0.0 {
                        next.push(Ray {
                            v: v / norm,
                            tight: common | (1 << j),
                        });
                    }
                }
            }
            processed |= 1 << j;
            rays = next;
        }
        // Distinct rays only (a ray reached twice within rounding).
        let mut facets: Vec<Vector6<f64>> = Vec::with_capacity(rays.len());
        for r in rays {
            if !facets.iter().any(|f| (f - r.v).amax() < 1e-9) {
                facets.push(r.v);
            }
        }
        Ok(Self { facets })
    }

    /// The unit facet normals h_i: w is in the cone iff h_i . w <= 0 for every i.
    pub fn facets(&self) -> &[Vector6<f64>] {
        &self.facets
    }

    /// The largest h_i . w: <= 0 inside the cone, its distance outside from the face it
    /// violates most.
    pub fn violation(&self, w: &Vector6<f64>) -> f64 {
        self.facets
            .iter()
            .map(|h| h.dot(w))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object::{ContactModel, Cuboid, PaperContactModel};

    fn generators<const K: usize, const NL: usize>(m: &ContactModel<K, NL>) -> Vec<Vector6<f64>> {
        m.grasp_edges()
            .column_iter()
            .map(|c| c.into_owned())
            .collect()
    }

    /// Whether `w` is a non-negative combination of the columns of G F-hat (an LP, by
    /// Clarabel): the reference the faces are checked against.
    fn in_cone_by_lp<const K: usize, const NL: usize>(
        m: &ContactModel<K, NL>,
        w: &Vector6<f64>,
    ) -> bool {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::*;
        let ge = m.grasp_edges();
        // Variables Lambda (NL) and t: min t s.t. G F Lambda + t (-w) ... simpler: feasibility
        // of G F Lambda = w, Lambda >= 0 as: min 0 s.t. [GF; -I] Lambda + s = [w; 0],
        // s in {0}^6 x R+^NL.
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        for j in 0..NL {
            for i in 0..6 {
                rows.push(i);
                cols.push(j);
                vals.push(ge[(i, j)]);
            }
            rows.push(6 + j);
            cols.push(j);
            vals.push(-1.0);
        }
        let a = CscMatrix::new_from_triplets(6 + NL, NL, rows, cols, vals);
        let p = CscMatrix::zeros((NL, NL));
        let q = vec![0.0; NL];
        let mut b = vec![0.0; 6 + NL];
        b[..6].copy_from_slice(w.as_slice());
        let cones = [ZeroConeT(6), NonnegativeConeT(NL)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .unwrap();
        let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
        s.solve();
        matches!(
            s.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        )
    }

    #[test]
    fn faces_agree_with_the_lp_on_random_wrenches() {
        let cuboid = Cuboid::paper();
        let m = PaperContactModel::new(&cuboid).unwrap();
        let cone = WrenchCone::from_generators(&generators(&m)).unwrap();
        // Every generator lies on or inside every face, each face is tight at 5 independent
        // generators.
        let g = generators(&m);
        for h in cone.facets() {
            let tight: Vec<&Vector6<f64>> = g.iter().filter(|v| h.dot(v).abs() < 1e-9).collect();
            assert!(g.iter().all(|v| h.dot(v) <= 1e-9));
            let mat = DMatrix::from_fn(tight.len(), 6, |i, k| tight[i][k]);
            assert_eq!(mat.rank(1e-9), 5, "face {h:?} is not a facet");
        }
        let mut rng = 12345u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng as f64 / u64::MAX as f64) * 2.0 - 1.0
        };
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..400 {
            // Wrenches around the resting one (0, 0, m g, 0, 0, 0), scaled like it.
            let w = Vector6::new(
                0.4 * next(),
                0.4 * next(),
                2.3 + 2.0 * next(),
                0.05 * next(),
                0.05 * next(),
                0.01 * next(),
            );
            let v = cone.violation(&w);
            if v.abs() < 1e-6 {
                continue; // on the boundary within the LP's tolerance
            }
            assert_eq!(v < 0.0, in_cone_by_lp(&m, &w), "w = {w:?}, violation {v}");
            if v < 0.0 {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        assert!(
            inside > 50 && outside > 50,
            "{inside} inside, {outside} outside"
        );
    }

    #[test]
    fn the_needed_wrench_of_a_translating_object_and_the_pyramid_limits() {
        let m = PaperContactModel::new(&Cuboid::paper()).unwrap();
        let cone = WrenchCone::from_generators(&generators(&m)).unwrap();
        // A translating object needs F_o = (m (a - g) in {O}, 0): no moment about its centre
        // of mass, so the normal forces redistribute to cancel the friction's moment. Along
        // an edge direction (x) each k = 4 inscribed pyramid allows mu f_n,i, in the
        // diagonal mu f_n,i / sqrt(2): the totals are mu f_n and mu f_n / sqrt(2).
        let (mu, f_n) = (0.2, 2.0);
        let w = |fx: f64, fy: f64| Vector6::new(fx, fy, f_n, 0.0, 0.0, 0.0);
        assert!(cone.violation(&w(0.99 * mu * f_n, 0.0)) < 0.0);
        assert!(cone.violation(&w(1.01 * mu * f_n, 0.0)) > 0.0);
        let d = mu * f_n / 2.0; // each component of the diagonal limit mu f_n / sqrt(2)
        assert!(cone.violation(&w(0.99 * d, 0.99 * d)) < 0.0);
        assert!(cone.violation(&w(1.01 * d, 1.01 * d)) > 0.0);
        // Lifting off: a negative normal force.
        assert!(cone.violation(&Vector6::new(0.0, 0.0, -0.1, 0.0, 0.0, 0.0)) > 0.0);
    }
}
