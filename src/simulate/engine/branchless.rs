//! Selects without branches for the period loop, where the conditions
//! (delivery, the alias table's coin) are coin flips that a branch
//! predictor gets wrong half the time.

/// `x` with its value hidden from the optimiser. x86 has no conditional
/// move for floats, and the compiler turned this loop's selects on the
/// delivery flag into branches (`select_unpredictable` too, and bit masks
/// it saw through), which delivery, a coin flip, mispredicts; a mask made
/// from a hidden flag stays arithmetic. An empty `asm!` hides it (no
/// instruction is emitted; elsewhere than x86-64 the value passes as is).
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
pub(super) fn opaque(mut x: u64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: an empty template: no instruction, no memory, the register
    // unchanged.
    unsafe {
        std::arch::asm!("/* {0} */", inout(reg) x, options(pure, nomem, nostack, preserves_flags));
    }
    x
}

/// `a` where the mask `m` is all ones, `b` where it is zero (bit for bit).
#[inline(always)]
pub(super) fn select(m: u64, a: f64, b: f64) -> f64 {
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}
