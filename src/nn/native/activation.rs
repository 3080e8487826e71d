//! Activations and their backward passes, with the branch-free rational tanh.

use super::*;
use crate::nn::Activation;

/// Max |x| of the rational tanh: tanh(±TANH_CLAMP) is within 3e-7 of ±1.
pub(super) const TANH_CLAMP: f32 = 7.905_311;

/// tanh(x) as a [13/6] rational function of x (Eigen's `generic_fast_tanh_float`
/// coefficients), on x clamped to ±7.905311 (`TANH_CLAMP`). Max abs error < 1e-6 on all
/// of f32 (tested); NaN stays NaN; no branches, so loops over it vectorise.
#[inline(always)]
pub fn tanh_approx(x: f32) -> f32 {
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = x2 * A13 + A11;
    p = x2 * p + A9;
    p = x2 * p + A7;
    p = x2 * p + A5;
    p = x2 * p + A3;
    p = x2 * p + A1;
    p *= x;
    let mut q = x2 * B6 + B4;
    q = x2 * q + B2;
    q = x2 * q + B0;
    p / q
}

pub(in crate::nn) fn activate(isa: Isa, act: Activation, z: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => {
            for v in z.iter_mut() {
                *v = v.max(0.0);
            }
        }
        Activation::Tanh => match isa {
            Isa::Portable => tanh_slice(z),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
            Isa::Avx2Fma => unsafe { tanh_slice_avx2(z) },
        },
        Activation::Sigmoid => {
            for v in z.iter_mut() {
                *v = 1.0 / (1.0 + (-*v).exp());
            }
        }
    }
}

#[inline(always)]
pub(super) fn tanh_slice(z: &mut [f32]) {
    for v in z.iter_mut() {
        *v = tanh_approx(*v);
    }
}

/// Wider registers only: no FMA inside tanh, so both builds give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn tanh_slice_avx2(z: &mut [f32]) {
    tanh_slice(z)
}

/// `dy ← dy ⊙ act'(z)`, the derivative written in terms of the output `y = act(z)`.
pub(super) fn act_backward(act: Activation, y: &[f32], dy: &mut [f32]) {
    match act {
        Activation::Identity => {}
        Activation::Relu => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d = if v > 0.0 { *d } else { 0.0 };
            }
        }
        Activation::Tanh => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d *= 1.0 - v * v;
            }
        }
        Activation::Sigmoid => {
            for (d, &v) in dy.iter_mut().zip(y) {
                *d *= v * (1.0 - v);
            }
        }
    }
}
