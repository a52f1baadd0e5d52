//! Table interpolation: clamped, bounded, panic-free.
//!
//! The hot path uses uniform grids ([`Uniform1`], [`Uniform2`]): the cell index
//! is found by one multiplication, no search. [`interp1`] handles a general
//! monotone axis with a bounded linear scan (for data that is not uniform;
//! not used per candidate). Every function clamps at the table edges and maps
//! a NaN argument to the lower edge, so the result is always finite when the
//! table is.

/// A 1-D table on a uniform axis `x0, x0 + dx, …, x0 + (N-1)·dx`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform1<const N: usize> {
    /// First grid point, in the unit of the axis.
    pub x0: f32,
    /// Grid step, `> 0`, in the unit of the axis.
    pub dx: f32,
    /// Values at the grid points.
    pub y: [f32; N],
}

impl<const N: usize> Uniform1<N> {
    /// Last grid point.
    pub const fn x_last(&self) -> f32 {
        self.x0 + self.dx * (N as f32 - 1.0)
    }

    /// Linear interpolation at `x`, clamped to the end values beyond the axis.
    #[inline]
    pub fn eval(&self, x: f32) -> f32 {
        lerp_uniform(&self.y, self.x0, 1.0 / self.dx, x)
    }

    /// True when the step is positive and every value finite.
    pub fn is_valid(&self) -> bool {
        N >= 2 && self.dx > 0.0 && self.x0.is_finite() && self.dx.is_finite() && all_finite(&self.y)
    }
}

/// A 2-D table on uniform axes: `z[i][j]` at `x0 + i·dx`, `y0 + j·dy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniform2<const NX: usize, const NY: usize> {
    /// First point of the first (row) axis.
    pub x0: f32,
    /// Step of the first axis, `> 0`.
    pub dx: f32,
    /// First point of the second (column) axis.
    pub y0: f32,
    /// Step of the second axis, `> 0`.
    pub dy: f32,
    /// Values, `z[row][column]`.
    pub z: [[f32; NY]; NX],
}

impl<const NX: usize, const NY: usize> Uniform2<NX, NY> {
    /// The row at `x` (interpolated between the two neighbouring rows, clamped):
    /// a 1-D table over the second axis. This is the per-step precomputation
    /// when `x` (a shaft speed) is fixed for all candidates.
    pub fn row_at(&self, x: f32) -> Uniform1<NY> {
        let (i, t) = cell(self.x0, 1.0 / self.dx, NX, x);
        let mut y = [0.0f32; NY];
        let mut j = 0;
        while j < NY {
            let a = self.z[i][j];
            let b = self.z[i + 1][j];
            y[j] = a + (b - a) * t;
            j += 1;
        }
        Uniform1 {
            x0: self.y0,
            dx: self.dy,
            y,
        }
    }

    /// Bilinear interpolation, clamped at all edges.
    pub fn eval(&self, x: f32, y: f32) -> f32 {
        let (i, t) = cell(self.x0, 1.0 / self.dx, NX, x);
        let (j, u) = cell(self.y0, 1.0 / self.dy, NY, y);
        let z00 = self.z[i][j];
        let z01 = self.z[i][j + 1];
        let z10 = self.z[i + 1][j];
        let z11 = self.z[i + 1][j + 1];
        let a = z00 + (z01 - z00) * u;
        let b = z10 + (z11 - z10) * u;
        a + (b - a) * t
    }

    /// True when both steps are positive and every value finite.
    pub fn is_valid(&self) -> bool {
        NX >= 2 && NY >= 2 && self.dx > 0.0 && self.dy > 0.0 && self.z.iter().all(|r| all_finite(r))
    }
}

/// Cell index `i` (`0..=n-2`) and fraction `t` (`0..=1`) of `x` on a uniform
/// axis with first point `x0` and inverse step `inv_dx`. Clamps; NaN → 0.
#[inline]
pub fn cell(x0: f32, inv_dx: f32, n: usize, x: f32) -> (usize, f32) {
    if n < 2 {
        return (0, 0.0);
    }
    let s = (x - x0) * inv_dx;
    let last = (n - 1) as f32;
    // NaN (and everything at or below the first point) → the first cell.
    if s.is_nan() || s <= 0.0 {
        return (0, 0.0);
    }
    if s >= last {
        return (n - 2, 1.0);
    }
    // `as` saturates, never panics; s is in (0, last) here.
    let i = s as usize;
    let i = if i > n - 2 { n - 2 } else { i };
    (i, s - i as f32)
}

/// Linear interpolation in `y` on a uniform axis (first point `x0`, inverse
/// step `inv_dx`), clamped at both ends.
#[inline]
pub fn lerp_uniform<const N: usize>(y: &[f32; N], x0: f32, inv_dx: f32, x: f32) -> f32 {
    if N == 0 {
        return 0.0;
    }
    if N == 1 {
        return y[0];
    }
    let (i, t) = cell(x0, inv_dx, N, x);
    let a = y[i];
    let b = y[i + 1];
    a + (b - a) * t
}

/// Linear interpolation on a general strictly increasing axis `xs`, clamped
/// at both ends. Bounded scan over `N` points (no recursion, no search tree);
/// NaN maps to the first value. `N == 0` gives 0.
pub fn interp1<const N: usize>(xs: &[f32; N], ys: &[f32; N], x: f32) -> f32 {
    if N == 0 {
        return 0.0;
    }
    if x.is_nan() || x <= xs[0] {
        return ys[0];
    }
    if x >= xs[N - 1] {
        return ys[N - 1];
    }
    let mut i = 0;
    while i + 1 < N {
        if x < xs[i + 1] {
            let dx = xs[i + 1] - xs[i];
            let t = if dx > 0.0 { (x - xs[i]) / dx } else { 0.0 };
            return ys[i] + (ys[i + 1] - ys[i]) * t;
        }
        i += 1;
    }
    ys[N - 1]
}

/// True when every value is finite.
pub fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// True when the axis is strictly increasing (and finite).
pub fn strictly_increasing(v: &[f32]) -> bool {
    all_finite(v) && v.windows(2).all(|w| w[1] > w[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Uniform1<4> = Uniform1 {
        x0: 1.0,
        dx: 2.0,
        y: [10.0, 20.0, 40.0, 30.0],
    };

    #[test]
    fn uniform_at_between_and_beyond_grid_points() {
        // at grid points
        assert_eq!(T.eval(1.0), 10.0);
        assert_eq!(T.eval(3.0), 20.0);
        assert_eq!(T.eval(5.0), 40.0);
        assert_eq!(T.eval(7.0), 30.0);
        // between: 4.0 is half-way 20..40; 6.5 is 3/4 of 40..30
        assert_eq!(T.eval(4.0), 30.0);
        assert_eq!(T.eval(6.5), 32.5);
        assert_eq!(T.eval(1.5), 12.5);
        // beyond the edges: clamped
        assert_eq!(T.eval(-100.0), 10.0);
        assert_eq!(T.eval(100.0), 30.0);
        assert_eq!(T.eval(f32::INFINITY), 30.0);
        assert_eq!(T.eval(f32::NEG_INFINITY), 10.0);
        assert_eq!(T.eval(f32::NAN), 10.0);
        assert_eq!(T.x_last(), 7.0);
        assert!(T.is_valid());
    }

    #[test]
    fn general_axis_matches_hand_values() {
        let xs = [0.0, 0.1, 0.2, 0.4];
        let ys = [72.0, 15.2, 8.4, 4.9];
        assert_eq!(interp1(&xs, &ys, 0.1), 15.2);
        // 0.3 is half-way between 0.2 and 0.4: (8.4 + 4.9)/2 = 6.65
        assert!((interp1(&xs, &ys, 0.3) - 6.65).abs() < 1e-5);
        assert_eq!(interp1(&xs, &ys, -1.0), 72.0);
        assert_eq!(interp1(&xs, &ys, 2.0), 4.9);
        assert_eq!(interp1(&xs, &ys, f32::NAN), 72.0);
        assert!(strictly_increasing(&xs));
        assert!(!strictly_increasing(&[0.0, 0.0]));
        assert!(!strictly_increasing(&[0.0, f32::NAN]));
    }

    #[test]
    fn bilinear_and_row_agree_with_hand_values() {
        let t = Uniform2::<2, 3> {
            x0: 0.0,
            dx: 10.0,
            y0: 0.0,
            dy: 1.0,
            z: [[0.0, 1.0, 2.0], [10.0, 11.0, 12.0]],
        };
        // z = x + y on this grid
        assert!((t.eval(5.0, 1.5) - 6.5).abs() < 1e-6);
        assert_eq!(t.eval(-5.0, 9.0), 2.0);
        assert_eq!(t.eval(50.0, -9.0), 10.0);
        let r = t.row_at(2.5);
        assert_eq!(r.y, [2.5, 3.5, 4.5]);
        assert!((r.eval(0.5) - 3.0).abs() < 1e-6);
        assert!(t.is_valid());
    }
}
