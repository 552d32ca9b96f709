//! Every per-call quantity of the model runs without touching the heap: a counting global
//! allocator sees zero allocations across thousands of calls (construction may allocate).
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only forwards to System

use pneumarm_model::{ArmModel, JointVector, Side};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn model_calls_do_not_allocate() {
    let arm = ArmModel::from_description(Side::Left).unwrap();
    let sensor = arm.frame_id("left_ft_sensor").unwrap();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut acc = 0.0;
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        let q = JointVector::from_fn(|i, _| (t * (i + 1) as f64).sin());
        let qd = JointVector::from_fn(|i, _| (t + i as f64).cos());
        acc += arm.tool_pose(&q).translation.vector.x;
        acc += arm.frame_pose(&q, sensor).translation.vector.y;
        acc += arm.jacobian(&q)[(0, 0)];
        acc += arm.tool_pose_and_jacobian(&q).1[(1, 1)];
        acc += arm.mass_matrix(&q)[(2, 2)];
        acc += arm.gravity(&q)[1];
        acc += arm.coriolis_centrifugal(&q, &qd)[2];
        acc += arm.nonlinear_effects(&q, &qd)[3];
        acc += arm.inverse_dynamics(&q, &qd, &qd)[4];
        acc += arm.forward_dynamics(&q, &qd, &qd).unwrap()[5];
        acc += arm.kinetic_energy(&q, &qd) + arm.potential_energy(&q);
        acc += arm
            .frame_poses(&q)
            .map(|(_, p)| p.translation.vector.z)
            .sum::<f64>();
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "heap allocations during model calls");
}
