//! Runtime CPU dispatch for the nodes' hot loops (stereo's matchers, the register node's rasteriser).

/// Defines `fn name(args) -> ret { body }` that runs an AVX2 build of `body` when the CPU supports it;
/// `multiversion! { avx512; fn … }` also builds it for AVX-512 (F, VL, BW, DQ), run first where the CPU
/// has those (opted into per function, where 16 lanes were measured to pay). Everything the body calls
/// must be `#[inline(always)]` to be compiled for each. Exported for the other nodes' hot loops
/// (`plantstereo_runtime::multiversion!`).
#[macro_export]
macro_rules! multiversion {
    (@expand [$($wide:ident)?] $(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn portable($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                $crate::multiversion!(@wide [$($wide)?] ($($arg: $ty),*) $(-> $ret)?);
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    portable($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the running CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            portable($($arg),*)
        }
    };
    (@wide [] ($($arg:ident: $ty:ty),*) $(-> $ret:ty)?) => {};
    (@wide [avx512] ($($arg:ident: $ty:ty),*) $(-> $ret:ty)?) => {
        #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
            portable($($arg),*)
        }
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            // SAFETY: the running CPU supports these AVX-512 subsets, checked just above.
            return unsafe { avx512($($arg),*) };
        }
    };
    (avx512; $($function:tt)*) => {
        $crate::multiversion!(@expand [avx512] $($function)*);
    };
    ($($function:tt)*) => {
        $crate::multiversion!(@expand [] $($function)*);
    };
}
