//! Convex polygons in the (u, x) = (s-ddot, s-dot^2) plane: the feasible set of one grid
//! point of the time-optimal planner, as the intersection of half-planes.

/// A half-plane `a u + b x <= c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    /// Coefficient of u = s-ddot.
    pub a: f64,
    /// Coefficient of x = s-dot^2.
    pub b: f64,
    /// Right-hand side.
    pub c: f64,
}

impl HalfPlane {
    /// `a u + b x <= c`.
    pub fn new(a: f64, b: f64, c: f64) -> Self {
        Self { a, b, c }
    }

    /// c - (a u + b x): >= 0 inside.
    pub fn slack(&self, u: f64, x: f64) -> f64 {
        self.c - (self.a * u + self.b * x)
    }
}

/// A convex polygon, its vertices in order (empty when the set is empty).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polygon {
    vertices: Vec<(f64, f64)>,
}

impl Polygon {
    /// The box `[u_lo, u_hi] x [x_lo, x_hi]`.
    pub fn rectangle(u_lo: f64, u_hi: f64, x_lo: f64, x_hi: f64) -> Self {
        Self {
            vertices: vec![(u_lo, x_lo), (u_hi, x_lo), (u_hi, x_hi), (u_lo, x_hi)],
        }
    }

    /// Whether the polygon is empty.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// The vertices (u, x).
    pub fn vertices(&self) -> &[(f64, f64)] {
        &self.vertices
    }

    /// Cuts the polygon with `h` (Sutherland-Hodgman against one half-plane). Points within
    /// `rel_tol` (|a| |u|_max + |b| |x|_max + |c|) of the boundary count as inside, the
    /// rounding of the half-plane's evaluation at the polygon's scale, so that a face of
    /// zero width (an equality, two opposite half-planes) survives.
    pub fn clip(&mut self, h: &HalfPlane, rel_tol: f64) {
        let (um, xm) = self.vertices.iter().fold((0.0_f64, 0.0_f64), |(a, b), v| {
            (a.max(v.0.abs()), b.max(v.1.abs()))
        });
        let tol = rel_tol * (h.a.abs() * um + h.b.abs() * xm + h.c.abs());
        let n = self.vertices.len();
        if n == 0 {
            return;
        }
        let mut out = Vec::with_capacity(n + 1);
        for k in 0..n {
            let p = self.vertices[k];
            let q = self.vertices[(k + 1) % n];
            let (sp, sq) = (h.slack(p.0, p.1), h.slack(q.0, q.1));
            let (p_in, q_in) = (sp >= -tol, sq >= -tol);
            if p_in {
                out.push(p);
            }
            if p_in != q_in {
                // The crossing of the boundary on the edge p -> q (clamped: a vertex inside
                // only by the tolerance must not extrapolate the edge).
                let t = (sp / (sp - sq)).clamp(0.0, 1.0);
                if t.is_finite() {
                    out.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
                }
            }
        }
        if out.len() < 3 {
            // A segment or a point: keep it as a degenerate polygon if any point survived.
            out.dedup();
        }
        self.vertices = out;
    }

    /// The smallest and largest x over the polygon, `None` when empty.
    pub fn x_range(&self) -> Option<(f64, f64)> {
        let mut it = self.vertices.iter().map(|v| v.1);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), x| (lo.min(x), hi.max(x))))
    }

    /// The range of u on the horizontal line through `x`, `None` when the line misses the
    /// polygon by more than `tol` in x. Points within `tol` of the line count (a face that
    /// should be horizontal may tilt by rounding).
    pub fn u_range_at(&self, x: f64, tol: f64) -> Option<(f64, f64)> {
        let n = self.vertices.len();
        let (band_lo, band_hi) = (x - tol, x + tol);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut include = |u: f64| {
            lo = lo.min(u);
            hi = hi.max(u);
        };
        for k in 0..n {
            let p = self.vertices[k];
            let q = self.vertices[(k + 1) % n];
            let dx = q.1 - p.1;
            // The edge's parameter range inside the band.
            let (t0, t1) = if dx == 0.0 {
                if p.1 < band_lo || p.1 > band_hi {
                    continue;
                }
                (0.0, 1.0)
            } else {
                let (a, b) = ((band_lo - p.1) / dx, (band_hi - p.1) / dx);
                let (a, b) = (a.min(b).max(0.0), a.max(b).min(1.0));
                if a > b {
                    continue;
                }
                (a, b)
            };
            include(p.0 + t0 * (q.0 - p.0));
            include(p.0 + t1 * (q.0 - p.0));
        }
        (lo <= hi).then_some((lo, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_a_box_gives_the_intersection() {
        let mut p = Polygon::rectangle(-10.0, 10.0, 0.0, 10.0);
        // x <= 4 - u (a diagonal) and x <= 3.
        p.clip(&HalfPlane::new(1.0, 1.0, 4.0), 0.0);
        p.clip(&HalfPlane::new(0.0, 1.0, 3.0), 0.0);
        assert_eq!(p.x_range(), Some((0.0, 3.0)));
        let (lo, hi) = p.u_range_at(2.0, 0.0).unwrap();
        assert!((lo + 10.0).abs() < 1e-12 && (hi - 2.0).abs() < 1e-12);
        assert!(p.u_range_at(3.5, 0.0).is_none());
        // A face that should be horizontal, tilted by rounding: the whole face counts.
        let tilted = Polygon {
            vertices: vec![(-1.0, 0.0), (1.0, 0.0), (1.0, 2.0 - 1e-15), (-1.0, 2.0)],
        };
        let (lo, hi) = tilted.u_range_at(2.0, 1e-12).unwrap();
        assert!((lo + 1.0).abs() < 1e-9 && (hi - 1.0).abs() < 1e-9);
        // An empty cut.
        p.clip(&HalfPlane::new(0.0, -1.0, -5.0), 0.0);
        assert!(p.is_empty());
        assert!(p.x_range().is_none());
    }

    #[test]
    fn a_zero_width_face_survives_with_tolerance() {
        let mut p = Polygon::rectangle(-1.0, 1.0, 0.0, 2.0);
        // x <= 1 and x >= 1: the segment x = 1.
        p.clip(&HalfPlane::new(0.0, 1.0, 1.0), 1e-12);
        p.clip(&HalfPlane::new(0.0, -1.0, -1.0), 1e-12);
        // The same face across a large box, as a diagonal equality x + 0.008 u = 0.
        let mut q = Polygon::rectangle(-6e5, 6e5, 0.0, 100.0);
        q.clip(&HalfPlane::new(0.008, 1.0, 0.0), 1e-12);
        q.clip(&HalfPlane::new(-0.008, -1.0, 0.0), 1e-12);
        let (lo, hi) = q.x_range().unwrap();
        assert!(lo.abs() < 1e-9 && (hi - 100.0).abs() < 1e-9, "{lo} {hi}");
        let (lo, hi) = p.x_range().unwrap();
        assert!((lo - 1.0).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12);
        let (ul, uh) = p.u_range_at(1.0, 1e-12).unwrap();
        assert!((ul + 1.0).abs() < 1e-12 && (uh - 1.0).abs() < 1e-12);
    }
}
