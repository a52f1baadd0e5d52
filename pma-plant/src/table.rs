//! Interpolation tables (1-D and 2-D) with their axes, as plain data.
//!
//! Linear (bilinear) interpolation that clamps at the edges of the axes
//! (DESIGN §4): outside the axis range the edge value is used. Axes must be
//! strictly increasing and every value finite; [`Table1::check`] and
//! [`Table2::check`] say which rule is broken.

use serde::{Deserialize, Serialize};

/// A 1-D table `y(x)`, linear between the points, clamped at the ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1 {
    /// Axis, strictly increasing (unit given by the field that holds the table).
    pub x: Vec<f64>,
    /// Values at the axis points, same length as `x`.
    pub y: Vec<f64>,
}

/// The segment of an axis where the last lookup of a slowly moving argument
/// landed ([`Table1::eval_near`]); one per table and argument. The default
/// holds no segment (the first lookup searches).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SegmentHint(usize);

/// The last lookup of one table at one argument ([`Table1::eval_memo`]): its
/// segment, argument and value. For an argument that is often exactly the
/// same from one lookup to the next (an engine speed read at the end of a
/// step and again at the start of the next). The default holds nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LookupMemo {
    hint: SegmentHint,
    /// `Some(bits of the argument)` once a lookup was made.
    arg_bits: Option<u64>,
    value: f64,
}

/// A 2-D table `z(x, y)`, bilinear, clamped at the edges; `z[i][j]` is the
/// value at `x[i]`, `y[j]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table2 {
    /// First axis, strictly increasing.
    pub x: Vec<f64>,
    /// Second axis, strictly increasing.
    pub y: Vec<f64>,
    /// Values, `x.len()` rows of `y.len()` values.
    pub z: Vec<Vec<f64>>,
}

/// Index `i` and weight `w` such that `v ≈ axis[i]·(1−w) + axis[i+1]·w`,
/// clamped to the axis range. `axis` has at least two points.
#[inline(always)]
fn locate(axis: &[f64], v: f64) -> (usize, f64) {
    let n = axis.len();
    if v <= axis[0] {
        return (0, 0.0);
    }
    if v >= axis[n - 1] {
        return (n - 2, 1.0);
    }
    // axis[i] <= v < axis[i + 1]
    // The axis is strictly increasing, so the points `<= v` are a prefix and
    // their count is the partition point; counting has no data-dependent
    // branches (the axes are short).
    let i = axis[1..n - 1].iter().filter(|&&a| a <= v).count();
    let w = (v - axis[i]) / (axis[i + 1] - axis[i]);
    (i, w)
}

/// [`locate`] starting from the segment `*hint` (the one found last time):
/// when `v` still lies in it, no search; else [`locate`], and `*hint` becomes
/// the segment found. Returns exactly what [`locate`] returns.
#[inline(always)]
fn locate_near(axis: &[f64], v: f64, hint: &mut usize) -> (usize, f64) {
    let n = axis.len();
    let i = *hint;
    if i + 1 < n && axis[i] <= v && v < axis[i + 1] {
        return (i, (v - axis[i]) / (axis[i + 1] - axis[i]));
    }
    let (i, w) = locate(axis, v);
    *hint = i;
    (i, w)
}

fn check_axis(axis: &[f64], name: &str) -> Result<(), String> {
    if axis.len() < 2 {
        return Err(format!("axis `{name}` needs at least 2 points"));
    }
    for (k, v) in axis.iter().enumerate() {
        if !v.is_finite() {
            return Err(format!("axis `{name}` point {k} is not finite"));
        }
    }
    for k in 1..axis.len() {
        if axis[k] <= axis[k - 1] {
            return Err(format!(
                "axis `{name}` must be strictly increasing (point {k}: {} after {})",
                axis[k],
                axis[k - 1]
            ));
        }
    }
    Ok(())
}

impl Table1 {
    /// Builds a table from its points (not checked; see [`Table1::check`]).
    pub fn new(x: &[f64], y: &[f64]) -> Self {
        Self {
            x: x.to_vec(),
            y: y.to_vec(),
        }
    }

    /// Interpolated value at `v`, clamped at the ends.
    #[inline(always)]
    pub fn eval(&self, v: f64) -> f64 {
        let (i, w) = locate(&self.x, v);
        self.y[i] + (self.y[i + 1] - self.y[i]) * w
    }

    /// [`Table1::eval`] with the segment search started at `*hint` (see
    /// [`SegmentHint`]): the same value, bit for bit; cheaper when the argument
    /// moves slowly (a SOC, a speed), as it mostly stays in one segment.
    #[inline(always)]
    pub fn eval_near(&self, v: f64, hint: &mut SegmentHint) -> f64 {
        let (i, w) = locate_near(&self.x, v, &mut hint.0);
        self.y[i] + (self.y[i + 1] - self.y[i]) * w
    }

    /// [`Table1::eval_near`] remembering the last argument and value in
    /// `memo`: the same argument bit for bit gives the value without a
    /// lookup, any other is looked up from the memo's segment. The same
    /// value as [`Table1::eval`], bit for bit.
    #[inline(always)]
    pub fn eval_memo(&self, v: f64, memo: &mut LookupMemo) -> f64 {
        if memo.arg_bits == Some(v.to_bits()) {
            return memo.value;
        }
        let y = self.eval_near(v, &mut memo.hint);
        memo.arg_bits = Some(v.to_bits());
        memo.value = y;
        y
    }

    /// Checks the rules: ≥ 2 points, strictly increasing finite axis, one
    /// finite value per point, every value in `[min, max]`.
    pub fn check(&self, min: f64, max: f64) -> Result<(), String> {
        check_axis(&self.x, "x")?;
        if self.y.len() != self.x.len() {
            return Err(format!(
                "`y` has {} values but `x` has {} points",
                self.y.len(),
                self.x.len()
            ));
        }
        for (k, v) in self.y.iter().enumerate() {
            if !v.is_finite() || *v < min || *v > max {
                return Err(format!("value y[{k}] = {v} outside [{min}, {max}]"));
            }
        }
        Ok(())
    }
}

impl Table2 {
    /// Interpolated value at `(u, v)`, clamped at the edges.
    #[inline(always)]
    pub fn eval(&self, u: f64, v: f64) -> f64 {
        let (i, wu) = locate(&self.x, u);
        let (j, wv) = locate(&self.y, v);
        let a = self.z[i][j] + (self.z[i][j + 1] - self.z[i][j]) * wv;
        let b = self.z[i + 1][j] + (self.z[i + 1][j + 1] - self.z[i + 1][j]) * wv;
        a + (b - a) * wu
    }

    /// [`Table2::eval`] with the searches started at `hints` (first axis,
    /// second axis; see [`SegmentHint`]): the same value, bit for bit.
    #[inline(always)]
    pub fn eval_near(&self, u: f64, v: f64, hints: &mut [SegmentHint; 2]) -> f64 {
        let (i, wu) = locate_near(&self.x, u, &mut hints[0].0);
        let (j, wv) = locate_near(&self.y, v, &mut hints[1].0);
        let a = self.z[i][j] + (self.z[i][j + 1] - self.z[i][j]) * wv;
        let b = self.z[i + 1][j] + (self.z[i + 1][j + 1] - self.z[i + 1][j]) * wv;
        a + (b - a) * wu
    }

    /// Checks the rules: strictly increasing finite axes, `x.len()` rows of
    /// `y.len()` finite values in `[min, max]`.
    pub fn check(&self, min: f64, max: f64) -> Result<(), String> {
        check_axis(&self.x, "x")?;
        check_axis(&self.y, "y")?;
        if self.z.len() != self.x.len() {
            return Err(format!(
                "`z` has {} rows but `x` has {} points",
                self.z.len(),
                self.x.len()
            ));
        }
        for (i, row) in self.z.iter().enumerate() {
            if row.len() != self.y.len() {
                return Err(format!(
                    "row z[{i}] has {} values but `y` has {} points",
                    row.len(),
                    self.y.len()
                ));
            }
            for (j, v) in row.iter().enumerate() {
                if !v.is_finite() || *v < min || *v > max {
                    return Err(format!("value z[{i}][{j}] = {v} outside [{min}, {max}]"));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_clamps() {
        let t = Table1::new(&[0.0, 1.0, 3.0], &[10.0, 20.0, 0.0]);
        assert_eq!(t.eval(-5.0), 10.0);
        assert_eq!(t.eval(0.5), 15.0);
        assert_eq!(t.eval(2.0), 10.0);
        assert_eq!(t.eval(9.0), 0.0);
        let m = Table2 {
            x: vec![0.0, 2.0],
            y: vec![0.0, 1.0],
            z: vec![vec![0.0, 1.0], vec![2.0, 5.0]],
        };
        // hand: at (1, 0.5): rows 0.5 and 3.5, mean 2.0
        assert_eq!(m.eval(1.0, 0.5), 2.0);
        assert_eq!(m.eval(5.0, 5.0), 5.0);
    }

    #[test]
    fn locate_on_uneven_axes() {
        let t = Table1::new(
            &[0.0, 0.1, 0.2, 5.0, 9.0, 10.0],
            &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        );
        for (v, want) in [
            (0.05, 0.5),
            (0.15, 1.5),
            (2.6, 2.5),
            (7.0, 3.5),
            (9.5, 4.5),
            (0.1, 1.0),
            (5.0, 3.0),
        ] {
            assert!((t.eval(v) - want).abs() < 1e-12, "{v}");
        }
    }

    #[test]
    fn lookups_from_a_hint_are_the_plain_ones() {
        let t = Table1::new(
            &[0.0, 0.1, 0.2, 5.0, 9.0, 10.0],
            &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        );
        let m = Table2 {
            x: vec![0.0, 2.0, 3.0],
            y: vec![-1.0, 0.0, 1.0, 4.0],
            z: vec![
                vec![0.0, 1.0, 2.0, 3.0],
                vec![2.0, 5.0, 1.0, 0.5],
                vec![7.0, 1.0, 3.0, 9.0],
            ],
        };
        // a slow sweep (the hint mostly right), jumps back and forth (mostly
        // wrong), the axis points, the ends and beyond, NaN
        let mut xs: Vec<f64> = (-40..=440).map(|k| k as f64 * 0.025).collect();
        xs.extend([
            9.7,
            0.05,
            10.0,
            -3.0,
            5.0,
            0.1,
            0.2,
            11.0,
            4.99,
            f64::NAN,
            0.15,
        ]);
        let (mut h1, mut h2) = (SegmentHint::default(), [SegmentHint::default(); 2]);
        for &x in &xs {
            assert_eq!(
                t.eval_near(x, &mut h1).to_bits(),
                t.eval(x).to_bits(),
                "{x}"
            );
            let y = 4.5 - x;
            assert_eq!(
                m.eval_near(x * 0.35, y, &mut h2).to_bits(),
                m.eval(x * 0.35, y).to_bits(),
                "{x}"
            );
        }
    }

    #[test]
    fn memoised_lookups_are_the_plain_ones() {
        let t = Table1::new(&[0.0, 0.1, 0.2, 5.0, 9.0], &[7.0, 1.0, 2.0, 3.0, -4.0]);
        let mut memo = LookupMemo::default();
        // repeats (the memo answers), moves within and across segments, the
        // ends, both zeros, NaN twice
        let xs = [
            0.15,
            0.15,
            0.16,
            3.0,
            3.0,
            9.5,
            9.5,
            -1.0,
            0.0,
            -0.0,
            -0.0,
            0.1,
            0.1,
            f64::NAN,
            f64::NAN,
            4.0,
        ];
        for x in xs {
            assert_eq!(
                t.eval_memo(x, &mut memo).to_bits(),
                t.eval(x).to_bits(),
                "{x}"
            );
        }
        // a memo answers only its own argument: after 3.0, 0.15 is 1.5 by hand
        let mut memo = LookupMemo::default();
        assert_eq!(t.eval_memo(3.0, &mut memo), t.eval(3.0));
        assert!((t.eval_memo(0.15, &mut memo) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn check_names_the_rule() {
        let t = Table1::new(&[0.0, 0.0], &[1.0, 1.0]);
        assert!(t
            .check(0.0, 2.0)
            .unwrap_err()
            .contains("strictly increasing"));
        let t = Table1::new(&[0.0, 1.0], &[1.0, f64::NAN]);
        assert!(t.check(0.0, 2.0).unwrap_err().contains("y[1]"));
    }
}
