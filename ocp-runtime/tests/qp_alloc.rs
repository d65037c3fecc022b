//! The Riccati interior-point and the dual active-set solvers allocate nothing per solve: a counting global
//! allocator (thread-local counter, so the multi-threaded test harness does not
//! interfere) sees zero allocations over many cold and warm solves of the tray QP and of
//! a random QP with general and soft constraints, including an infeasible and a NaN one,
//! with and without a preparation phase.

mod qp_common;
#[path = "qp_common/tray.rs"]
mod tray;

use ocp_runtime::alloc_count::{allocations, CountingAllocator};
use ocp_runtime::qp::{
    DasSettings, DualActiveSet, IpmSettings, QpDims, QpSolution, QpSolver, QpStatus, RiccatiIpm,
};
use qp_common::{random_qp, Kind, Shape};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(allocations() > before, "the counting allocator must count");
    drop(v);
}

/// Many warm and cold solves of the tray QP and of a random QP with general and soft rows,
/// an infeasible and a NaN one, with solvers from `make`: no allocation.
fn solves_allocate_nothing<S: QpSolver>(make: impl Fn(&QpDims) -> S) {
    let t = tray::load("qp_tray_A.json");
    let mut qp = t.qp.clone();
    let mut solver = make(&qp.dims);
    let mut sol = QpSolution::new(&qp.dims);
    let before = allocations();
    let mut solved = 0;
    for (i, x0) in t.x0seq.iter().take(50).enumerate() {
        // Every other solve after a preparation phase (before the state is known).
        if i % 2 == 0 {
            solver.prepare(&qp);
        }
        qp.x0.copy_from(x0);
        solved += usize::from(solver.solve(&qp, &mut sol, i % 5 != 0).status == QpStatus::Solved);
    }
    assert_eq!(allocations() - before, 0, "tray solves allocated");
    assert_eq!(solved, 50);

    let sh = Shape {
        n: 6,
        nx: 5,
        nu: 3,
        ng: 2,
        soft: true,
        kind: Kind::Regular,
        seed: 11,
    };
    let (mut rq, _) = random_qp(&sh);
    let mut solver = make(&rq.dims);
    let mut sol = QpSolution::new(&rq.dims);
    let (infeasible, _) = random_qp(&Shape {
        kind: Kind::Infeasible,
        soft: false,
        ..sh
    });
    let mut solver_inf = make(&infeasible.dims);
    let mut sol_inf = QpSolution::new(&infeasible.dims);
    let before = allocations();
    let mut statuses = [QpStatus::Solved; 4];
    for i in 0..20 {
        rq.x0[0] = 0.1 * i as f64;
        statuses[0] = solver.solve(&rq, &mut sol, i > 0).status;
    }
    statuses[1] = solver_inf.solve(&infeasible, &mut sol_inf, false).status;
    rq.x0[1] = f64::NAN;
    statuses[2] = solver.solve(&rq, &mut sol, true).status;
    rq.x0[1] = 0.0;
    statuses[3] = solver.solve(&rq, &mut sol, true).status;
    assert_eq!(allocations() - before, 0, "random-QP solves allocated");
    assert_eq!(
        statuses,
        [
            QpStatus::Solved,
            QpStatus::PrimalInfeasible,
            QpStatus::NanInData,
            QpStatus::Solved
        ]
    );
}

#[test]
fn riccati_solves_allocate_nothing() {
    solves_allocate_nothing(|dims| RiccatiIpm::new(dims, IpmSettings::default()).unwrap());
}

#[test]
fn dual_active_set_solves_allocate_nothing() {
    solves_allocate_nothing(|dims| DualActiveSet::new(dims, DasSettings::default()).unwrap());
}
