//! Run-time dispatch of the hot loops to wider vectors.
//!
//! The default build targets x86-64-v2 (SSE4.2), which every x86-64 machine
//! of the last fifteen years runs. The loops that dominate training (the
//! dense layers, the LSTM's, Adam) are compiled twice by [`multiversion!`]:
//! once for that baseline and once with AVX2, chosen once per process with
//! `is_x86_feature_detected!`. FMA is never enabled: results must be
//! byte-identical whatever the path, and every kernel is written so that
//! they are (a fixed summation order, no fused multiply-add; Rust never fuses
//! `a * b + c` unless told to).
//!
//! `OOI_SIMD=baseline` in the environment forces the baseline path, so that
//! CI can check on one machine that both paths give the same bytes. A build
//! whose target already has AVX2 (`-C target-cpu=native` on a recent
//! machine) compiles the AVX2 path only and never looks.

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
use std::sync::atomic::{AtomicU8, Ordering};

/// The instruction set the hot loops run with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// The build's own target (x86-64-v2 by default, or another processor).
    Baseline,
    /// AVX2 (256-bit vectors), without FMA.
    Avx2,
}

/// 0: not yet detected, 1: baseline, 2: AVX2.
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
static LEVEL: AtomicU8 = AtomicU8::new(0);

/// Whether the AVX2 path is taken; detected on the first call.
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[inline(always)]
pub(crate) fn avx2() -> bool {
    match LEVEL.load(Ordering::Relaxed) {
        0 => detect(),
        level => level == 2,
    }
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[cold]
fn detect() -> bool {
    let forced_off = std::env::var_os("OOI_SIMD").is_some_and(|v| v == "baseline");
    let avx2 = !forced_off && std::arch::is_x86_feature_detected!("avx2");
    LEVEL.store(if avx2 { 2 } else { 1 }, Ordering::Relaxed);
    avx2
}

/// Sets the path taken from now on (tests compare the two in one process).
#[cfg(all(test, target_arch = "x86_64", not(target_feature = "avx2")))]
pub(crate) fn force(avx2: bool) {
    LEVEL.store(if avx2 { 2 } else { 1 }, Ordering::Relaxed);
}

/// The instruction set the hot loops run with in this process.
pub fn level() -> Level {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    if avx2() {
        return Level::Avx2;
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    return Level::Avx2;
    #[allow(unreachable_code)]
    Level::Baseline
}

/// Defines `fn name(args) -> ret { body }` compiled twice, for the build's
/// target and with AVX2, and dispatching at run time. Everything the body
/// calls must be `#[inline(always)]` (or small enough to be inlined) for
/// it to be compiled with AVX2 as well.
macro_rules! multiversion {
    ($(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$attr])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn portable($($arg: $ty),*) $body
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn with_avx2($($arg: $ty),*) {
                    portable($($arg),*)
                }
                if $crate::nn::simd::avx2() {
                    // SAFETY: the processor has AVX2, checked at run time.
                    return unsafe { with_avx2($($arg),*) };
                }
            }
            portable($($arg),*)
        }
    };
}
pub(crate) use multiversion;
