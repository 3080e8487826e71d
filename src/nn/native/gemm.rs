//! The register-tiled matmul kernels, the dot-product kernel for narrow outputs, and transposes and column sums.

use super::*;

/// `C (m × q, row-major) = bias + A·B`, with `A(i, k) = a[i·rs + k·ks]` (so
/// either orientation of a row-major matrix) and `B (k × q)` row-major; each
/// row of C starts at `bias` (length q) or at zero. Sums run over k in order.
pub(in crate::nn) struct Gemm<'a> {
    pub(in crate::nn) m: usize,
    pub(in crate::nn) k: usize,
    pub(in crate::nn) q: usize,
    pub(in crate::nn) a: &'a [f32],
    pub(in crate::nn) rs: usize,
    pub(in crate::nn) ks: usize,
    pub(in crate::nn) b: &'a [f32],
    pub(in crate::nn) bias: Option<&'a [f32]>,
}

impl Gemm<'_> {
    pub(in crate::nn) fn run(&self, isa: Isa, c: &mut [f32]) {
        assert_eq!(c.len(), self.m * self.q, "Gemm: output length");
        assert_eq!(self.b.len(), self.k * self.q, "Gemm: B length");
        if self.m == 0 || self.q == 0 {
            return;
        }
        match isa {
            Isa::Portable => self.tiles::<8, false>(c),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
            Isa::Avx2Fma => unsafe { self.tiles_avx2(c) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(in crate::nn) unsafe fn tiles_avx2(&self, c: &mut [f32]) {
        self.tiles::<16, true>(c)
    }

    /// The rows of C in tiles, over k in blocks of [`KC`] so that B's panel
    /// stays in cache when k is long (a weight gradient sums over every row
    /// of the batch). Each block's sums start from the last block's values in
    /// C, so every element of C is the same chain of multiply-adds over k, in
    /// order, whatever the blocking and the tile.
    #[inline(always)]
    pub(in crate::nn) fn tiles<const NR: usize, const FMA: bool>(&self, c: &mut [f32]) {
        // Six rows per tile where they fill one (twelve accumulator vectors
        // of AVX2 beside B's two and the broadcast), then four, then one.
        let mut pack6: Vec<[f32; 6]> = Vec::with_capacity(KC.min(self.k));
        let mut pack4: Vec<[f32; 4]> = Vec::new();
        let mut pack1: Vec<[f32; 1]> = Vec::new();
        let mut k0 = 0;
        loop {
            let ks = k0..(k0 + KC).min(self.k);
            let mut i = 0;
            while i + 6 <= self.m {
                self.tile::<6, NR, FMA>(i, ks.clone(), &mut pack6, c);
                i += 6;
            }
            while i + 4 <= self.m {
                self.tile::<4, NR, FMA>(i, ks.clone(), &mut pack4, c);
                i += 4;
            }
            while i < self.m {
                self.tile::<1, NR, FMA>(i, ks.clone(), &mut pack1, c);
                i += 1;
            }
            k0 = ks.end;
            if k0 >= self.k {
                break;
            }
        }
    }

    /// Rows `i0 .. i0 + MR` of C over `ks`, in column chunks of NR
    /// accumulators each, starting from the bias (or zero) for the first
    /// block of k and from C itself after it. A's rows are packed first
    /// (`pack[k][r] = A(i0 + r, k)`), once per row tile and block.
    #[inline(always)]
    pub(in crate::nn) fn tile<const MR: usize, const NR: usize, const FMA: bool>(
        &self,
        i0: usize,
        ks: std::ops::Range<usize>,
        pack: &mut Vec<[f32; MR]>,
        c: &mut [f32],
    ) {
        let (q, rs, kst) = (self.q, self.rs, self.ks);
        let first = ks.start == 0;
        pack.clear();
        pack.extend(
            ks.clone()
                .map(|kk| std::array::from_fn(|r| self.a[(i0 + r) * rs + kk * kst])),
        );
        let b = &self.b[ks.start * q..ks.end * q];
        let mut j0 = 0;
        while j0 < q {
            let w = NR.min(q - j0);
            // The accumulators are only ever indexed by constants, so that they
            // live in registers; partial chunks go through padded copies.
            let mut init = [[0.0f32; NR]; MR];
            for (r, row) in init.iter_mut().enumerate() {
                if !first {
                    let at = (i0 + r) * q + j0;
                    row[..w].copy_from_slice(&c[at..at + w]);
                } else if let Some(bias) = self.bias {
                    row[..w].copy_from_slice(&bias[j0..j0 + w]);
                }
            }
            let acc = if w == NR {
                microkernel::<MR, NR, FMA>(pack, b, q, j0, init)
            } else {
                microkernel_partial::<MR, NR, FMA>(pack, b, q, j0, w, init)
            };
            for (r, row) in acc.iter().enumerate() {
                let at = (i0 + r) * q + j0;
                c[at..at + w].copy_from_slice(&row[..w]);
            }
            j0 += NR;
        }
    }
}

/// The block of k that one pass over B covers (its panel of KC × q floats
/// stays in the core's cache for the widths the networks have).
const KC: usize = 256;

/// `Σ_k pack[k][r]·B[k, j0 + j]` over a full chunk of NR columns, from `init`.
#[inline(always)]
pub(in crate::nn) fn microkernel<const MR: usize, const NR: usize, const FMA: bool>(
    pack: &[[f32; MR]],
    b: &[f32],
    q: usize,
    j0: usize,
    init: [[f32; NR]; MR],
) -> [[f32; NR]; MR] {
    let mut acc = init;
    for (ap, brow) in pack.iter().zip(b.chunks_exact(q)) {
        rank1::<MR, NR, FMA>(&mut acc, ap, &brow[j0..j0 + NR]);
    }
    acc
}

/// [`microkernel`] for the last `w < NR` columns (B read through a zero-padded row).
#[inline(always)]
pub(in crate::nn) fn microkernel_partial<const MR: usize, const NR: usize, const FMA: bool>(
    pack: &[[f32; MR]],
    b: &[f32],
    q: usize,
    j0: usize,
    w: usize,
    init: [[f32; NR]; MR],
) -> [[f32; NR]; MR] {
    let mut acc = init;
    let mut bv = [0.0f32; NR];
    for (ap, brow) in pack.iter().zip(b.chunks_exact(q)) {
        bv[..w].copy_from_slice(&brow[j0..j0 + w]);
        rank1::<MR, NR, FMA>(&mut acc, ap, &bv);
    }
    acc
}

/// `acc[r][j] += a[r]·b[j]`: one step of the k loop over the register tile.
#[inline(always)]
pub(in crate::nn) fn rank1<const MR: usize, const NR: usize, const FMA: bool>(
    acc: &mut [[f32; NR]; MR],
    a: &[f32; MR],
    b: &[f32],
) {
    let b = &b[..NR];
    for (row, &ar) in acc.iter_mut().zip(a) {
        for (c, &bj) in row.iter_mut().zip(b) {
            *c = madd::<FMA>(ar, bj, *c);
        }
    }
}

/// `z (n × out) = bias + X·Wᵀ` by dot products over the inputs, for narrow
/// outputs; `X (n × fan_in)`, `W (out × fan_in)`, both row-major.
pub(in crate::nn) fn dot_rows(
    isa: Isa,
    x: &[f32],
    w: &[f32],
    b: &[f32],
    fan_in: usize,
    z: &mut [f32],
) {
    match isa {
        Isa::Portable => dot_rows_impl::<8, false>(x, w, b, fan_in, z),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::Avx2Fma` is only chosen after run-time detection of both features.
        Isa::Avx2Fma => unsafe { dot_rows_avx2(x, w, b, fan_in, z) },
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(in crate::nn) unsafe fn dot_rows_avx2(
    x: &[f32],
    w: &[f32],
    b: &[f32],
    fan_in: usize,
    z: &mut [f32],
) {
    dot_rows_impl::<8, true>(x, w, b, fan_in, z)
}

#[inline(always)]
pub(in crate::nn) fn dot_rows_impl<const L: usize, const FMA: bool>(
    x: &[f32],
    w: &[f32],
    b: &[f32],
    fan_in: usize,
    z: &mut [f32],
) {
    let out = b.len();
    for (xr, zr) in x.chunks_exact(fan_in).zip(z.chunks_exact_mut(out)) {
        for ((wr, zo), &bo) in w.chunks_exact(fan_in).zip(zr.iter_mut()).zip(b) {
            let mut acc = [0.0f32; L];
            let xc = xr.chunks_exact(L);
            let wc = wr.chunks_exact(L);
            let mut tail = 0.0f32;
            for (&a, &v) in xc.remainder().iter().zip(wc.remainder()) {
                tail = madd::<FMA>(a, v, tail);
            }
            for (a, v) in xc.zip(wc) {
                for ((c, &aj), &vj) in acc.iter_mut().zip(a).zip(v) {
                    *c = madd::<FMA>(aj, vj, *c);
                }
            }
            // Fixed pairwise reduction of the lanes.
            let mut width = L;
            while width > 1 {
                width /= 2;
                let (lo, hi) = acc.split_at_mut(width);
                for (c, &h) in lo.iter_mut().zip(hi.iter()) {
                    *c += h;
                }
            }
            *zo = bo + (acc[0] + tail);
        }
    }
}

/// `dst (cols × rows) = srcᵀ` for `src (rows × cols)`, both row-major.
pub(in crate::nn) fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    for (r, row) in src.chunks_exact(cols).enumerate().take(rows) {
        for (c, &v) in row.iter().enumerate() {
            dst[c * rows + r] = v;
        }
    }
}

/// `dW (out × fan_in) = dZᵀ·X` for `dZ (n × out)` and `X (n × fan_in)`, both
/// row-major: directly when the input is at least as wide, else as its
/// transpose `Xᵀ·dZ` (the wider rows suit the kernel) transposed back.
#[allow(clippy::too_many_arguments)]
pub(in crate::nn) fn weight_grad(
    isa: Isa,
    dz: &[f32],
    x: &[f32],
    n: usize,
    out: usize,
    fan_in: usize,
    gw: &mut [f32],
) {
    if fan_in >= out {
        Gemm {
            m: out,
            k: n,
            q: fan_in,
            a: dz,
            rs: 1,
            ks: out,
            b: x,
            bias: None,
        }
        .run(isa, gw);
    } else {
        let mut gwt = vec![0.0f32; fan_in * out];
        Gemm {
            m: fan_in,
            k: n,
            q: out,
            a: x,
            rs: 1,
            ks: fan_in,
            b: dz,
            bias: None,
        }
        .run(isa, &mut gwt);
        transpose(&gwt, fan_in, out, gw);
    }
}

/// `out[j] = Σ_i m[i, j]` over the rows of `m (· × width)`, in row order.
pub(in crate::nn) fn column_sums(m: &[f32], width: usize, out: &mut [f32]) {
    out.fill(0.0);
    for row in m.chunks_exact(width) {
        for (o, &v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}
