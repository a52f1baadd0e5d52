//! `min` and `max` of two `f32` by one comparison each: `f32::min` and
//! `f32::max` are library calls on the Cortex-M4F (no `VMINNM` in FPv4).
//! Used where both operands are known not to be NaN.

/// The smaller of `a` and `b` by one comparison (`b` on a tie or a NaN):
/// `f32::min` is a library call on the Cortex-M4F.
#[inline]
pub(crate) fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}
/// The larger of `a` and `b` by one comparison (`b` on a tie or a NaN).
#[inline]
pub(crate) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}
