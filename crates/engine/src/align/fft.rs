//! A small radix-2 FFT over square grids, for cross-correlating floor plans.
//!
//! Iterative Cooley–Tukey (bit-reversal permutation, then butterflies) on
//! `(re, im)` pairs of `f32`; a 2-D transform is rows, then columns. Sizes are
//! powers of two. Site alignment needs only this, so it is not worth a crate.

/// A complex number as `(re, im)`.
pub type Complex = (f32, f32);

/// In-place 1-D FFT of `data` (length a power of two); `inverse` conjugates the
/// twiddles and divides by the length.
pub fn fft(data: &mut [Complex], inverse: bool) {
    let n = data.len();
    if n < 2 {
        return;
    }
    debug_assert!(n.is_power_of_two(), "FFT length {n} is not a power of two");
    let bits = n.trailing_zeros();
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            data.swap(i, j);
        }
    }
    let sign = if inverse { 1.0 } else { -1.0 };
    let mut len = 2;
    while len <= n {
        let angle = sign * std::f64::consts::TAU / len as f64;
        let half = len / 2;
        // Twiddles in f64, so long transforms do not accumulate rounding.
        let twiddles: Vec<Complex> = (0..half)
            .map(|k| {
                let a = angle * k as f64;
                (a.cos() as f32, a.sin() as f32)
            })
            .collect();
        for start in (0..n).step_by(len) {
            for k in 0..half {
                let (wr, wi) = twiddles[k];
                let (br, bi) = data[start + k + half];
                let t = (br * wr - bi * wi, br * wi + bi * wr);
                let u = data[start + k];
                data[start + k] = (u.0 + t.0, u.1 + t.1);
                data[start + k + half] = (u.0 - t.0, u.1 - t.1);
            }
        }
        len *= 2;
    }
    if inverse {
        let scale = 1.0 / n as f32;
        for v in data.iter_mut() {
            v.0 *= scale;
            v.1 *= scale;
        }
    }
}

/// In-place 2-D FFT of an `n × n` row-major grid.
pub fn fft2(grid: &mut [Complex], n: usize, inverse: bool) {
    debug_assert_eq!(grid.len(), n * n);
    for row in grid.chunks_mut(n) {
        fft(row, inverse);
    }
    let mut column = vec![(0.0, 0.0); n];
    for c in 0..n {
        for r in 0..n {
            column[r] = grid[r * n + c];
        }
        fft(&mut column, inverse);
        for r in 0..n {
            grid[r * n + c] = column[r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_then_inverse_is_the_identity() {
        let n = 8;
        let original: Vec<Complex> = (0..n * n).map(|i| ((i % 5) as f32, 0.0)).collect();
        let mut g = original.clone();
        fft2(&mut g, n, false);
        fft2(&mut g, n, true);
        for (a, b) in g.iter().zip(&original) {
            assert!(
                (a.0 - b.0).abs() < 1e-4 && a.1.abs() < 1e-4,
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn the_transform_of_an_impulse_is_flat_and_a_shift_is_a_phase() {
        let mut d = vec![(0.0, 0.0); 16];
        d[0] = (1.0, 0.0);
        fft(&mut d, false);
        assert!(d
            .iter()
            .all(|v| (v.0 - 1.0).abs() < 1e-6 && v.1.abs() < 1e-6));
        let mut s = vec![(0.0, 0.0); 16];
        s[4] = (1.0, 0.0);
        fft(&mut s, false);
        // e^{-2πi·k·4/16}: k = 1 gives −i.
        assert!(s[1].0.abs() < 1e-6 && (s[1].1 + 1.0).abs() < 1e-6);
    }
}
