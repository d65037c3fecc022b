//! Loader of the tray-shaped benchmark QPs `benches/data/qp_tray_{A,B}.json` (format in
//! `benches/data/README.md`), shared by the tray test and the QP benchmark.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use ocp_runtime::qp::{OcpQp, QpDims};
use serde_json::Value;

/// A benchmark QP with its sequence of initial states and HPIPM's reference solution
/// for the first one.
pub struct TrayQp {
    /// The QP, with `x0 = x0seq[0]`.
    pub qp: OcpQp,
    /// The 200 initial states, solved one after the other.
    pub x0seq: Vec<DVector<f64>>,
    /// HPIPM's states for `x0seq[0]` (N + 1).
    pub hpipm_x: Vec<DVector<f64>>,
    /// HPIPM's inputs for `x0seq[0]` (N).
    pub hpipm_u: Vec<DVector<f64>>,
    /// HPIPM's objective (without constant terms).
    pub hpipm_obj: f64,
}

fn num(v: &Value, what: &str) -> Result<f64, String> {
    v.as_f64()
        .ok_or_else(|| format!("{what}: expected a number, got {v}"))
}

fn vector(v: &Value, what: &str) -> Result<DVector<f64>, String> {
    let a = v
        .as_array()
        .ok_or_else(|| format!("{what}: expected an array"))?;
    let e: Result<Vec<f64>, String> = a.iter().map(|x| num(x, what)).collect();
    Ok(DVector::from_vec(e?))
}

fn matrix(v: &Value, rows: usize, cols: usize, what: &str) -> Result<DMatrix<f64>, String> {
    let a = v
        .as_array()
        .ok_or_else(|| format!("{what}: expected an array of rows"))?;
    if a.len() != rows {
        return Err(format!("{what}: {} rows, expected {rows}", a.len()));
    }
    let mut m = DMatrix::zeros(rows, cols);
    for (i, row) in a.iter().enumerate() {
        let r = vector(row, what)?;
        if r.len() != cols {
            return Err(format!(
                "{what}: row {i} has {} entries, expected {cols}",
                r.len()
            ));
        }
        m.row_mut(i).copy_from(&r.transpose());
    }
    Ok(m)
}

fn field<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("missing field `{key}`"))
}

fn usize_field(v: &Value, key: &str) -> Result<usize, String> {
    field(v, key)?
        .as_u64()
        .map(|x| x as usize)
        .ok_or_else(|| format!("`{key}` is not an unsigned integer"))
}

/// Parses one benchmark file's text.
pub fn parse(text: &str) -> Result<TrayQp, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let n = usize_field(&v, "N")?;
    let nx = usize_field(&v, "nx")?;
    let nu = usize_field(&v, "nu")?;
    let ng = usize_field(&v, "ng")?;
    let mut dims = QpDims::new(n, nx, nu);
    let (g_first, g_last) = if ng > 0 {
        let s = field(&v, "ng_stages")?
            .as_array()
            .ok_or("`ng_stages` is not an array")?;
        let f = s.first().and_then(Value::as_u64).ok_or("bad ng_stages")? as usize;
        let l = s.get(1).and_then(Value::as_u64).ok_or("bad ng_stages")? as usize;
        (f, l)
    } else {
        (1, 0)
    };
    for k in 0..=n {
        dims.ng[k] = if (g_first..=g_last).contains(&k) {
            ng
        } else {
            0
        };
    }
    let mut qp = OcpQp::new(dims).map_err(|e| e.to_string())?;
    let a = matrix(field(&v, "A")?, nx, nx, "A")?;
    let b = matrix(field(&v, "B")?, nx, nu, "B")?;
    let bo = vector(field(&v, "b")?, "b")?;
    let q = matrix(field(&v, "Q")?, nx, nx, "Q")?;
    let qe = matrix(field(&v, "Qe")?, nx, nx, "Qe")?;
    let r = matrix(field(&v, "R")?, nu, nu, "R")?;
    let qv = vector(field(&v, "q")?, "q")?;
    let qev = vector(field(&v, "qe")?, "qe")?;
    let rv = vector(field(&v, "r")?, "r")?;
    let (lbx, ubx) = (
        vector(field(&v, "lbx")?, "lbx")?,
        vector(field(&v, "ubx")?, "ubx")?,
    );
    let (lbu, ubu) = (
        vector(field(&v, "lbu")?, "lbu")?,
        vector(field(&v, "ubu")?, "ubu")?,
    );
    for k in 0..n {
        qp.a[k].copy_from(&a);
        qp.b[k].copy_from(&b);
        qp.b_offset[k].copy_from(&bo);
        qp.q_hess[k].copy_from(&q);
        qp.q_grad[k].copy_from(&qv);
        qp.r_hess[k].copy_from(&r);
        qp.r_grad[k].copy_from(&rv);
        qp.lbu[k].copy_from(&lbu);
        qp.ubu[k].copy_from(&ubu);
    }
    qp.q_hess[n].copy_from(&qe);
    qp.q_grad[n].copy_from(&qev);
    for k in 1..=n {
        qp.lbx[k].copy_from(&lbx);
        qp.ubx[k].copy_from(&ubx);
    }
    if ng > 0 {
        let c = matrix(field(&v, "C")?, ng, nx, "C")?;
        let d = matrix(field(&v, "D")?, ng, nu, "D")?;
        let (lg, ug) = (
            vector(field(&v, "lg")?, "lg")?,
            vector(field(&v, "ug")?, "ug")?,
        );
        for k in g_first..=g_last.min(n) {
            qp.c[k].copy_from(&c);
            if k < n {
                qp.d[k].copy_from(&d);
            }
            qp.lg[k].copy_from(&lg);
            qp.ug[k].copy_from(&ug);
        }
    }
    let list = |key: &str| -> Result<Vec<DVector<f64>>, String> {
        field(&v, key)?
            .as_array()
            .ok_or_else(|| format!("`{key}` is not an array"))?
            .iter()
            .map(|x| vector(x, key))
            .collect()
    };
    let x0seq = list("x0seq")?;
    qp.x0.copy_from(x0seq.first().ok_or("empty x0seq")?);
    Ok(TrayQp {
        qp,
        x0seq,
        hpipm_x: list("hpipm_x")?,
        hpipm_u: list("hpipm_u")?,
        hpipm_obj: num(field(&v, "hpipm_obj")?, "hpipm_obj")?,
    })
}

/// Loads `benches/data/<name>` of this crate.
pub fn load(name: &str) -> TrayQp {
    let path = format!("{}/benches/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    parse(&text).unwrap_or_else(|e| panic!("parsing {path}: {e}"))
}

/// Largest relative deviation of a solution from HPIPM's stored one:
/// `max(|x - x_hpipm|_inf, |u - u_hpipm|_inf) / max(1, |(x_hpipm, u_hpipm)|_inf)`.
pub fn deviation_from_hpipm(t: &TrayQp, sol: &ocp_runtime::qp::QpSolution) -> f64 {
    let mut scale = 1.0_f64;
    let mut diff = 0.0_f64;
    for (a, b) in sol
        .x
        .iter()
        .zip(&t.hpipm_x)
        .chain(sol.u.iter().zip(&t.hpipm_u))
    {
        for (p, q) in a.iter().zip(b.iter()) {
            scale = scale.max(q.abs());
            diff = diff.max((p - q).abs());
        }
    }
    diff / scale
}
