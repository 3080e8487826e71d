//! Which build of the kernels runs: the baseline vector unit, or AVX2 with FMA detected at run time.

/// Which build of the kernels runs (detected once per network).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::nn) enum Isa {
    /// The target's baseline vector unit, separate multiply and add.
    Portable,
    /// x86-64 AVX2 with fused multiply-add.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Isa {
    pub(in crate::nn) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2Fma;
        }
        Isa::Portable
    }
}

#[inline(always)]
pub(in crate::nn) fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}
