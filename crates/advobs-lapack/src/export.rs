//! The macro that stamps out the `s` (`f32`) and `d` (`f64`) `extern "C"`
//! entry points of one routine from its generic implementation.

/// `export! { #[doc] sname, dname => generic(arg: Ty, ...); }` defines
/// `#[unsafe(no_mangle)] pub unsafe extern "C" fn sname(...)` with `R = f32`
/// and `dname` with `R = f64` (write the element type as `R` in the
/// argument list). Each entry point holds a [`crate::util::ZeroUpper`] guard
/// and forwards to `generic::<R>(args...)`, whose contract it inherits.
macro_rules! export {
    (
        $(#[$m:meta])*
        $sname:ident, $dname:ident => $generic:ident ( $($arg:ident : $ty:ty),* $(,)? );
    ) => {
        #[doc(hidden)]
        pub mod $sname {
            #[allow(unused_imports)]
            use super::*;
            type R = f32;
            $(#[$m])*
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $sname($($arg: $ty),*) {
                let _zu = $crate::util::ZeroUpper;
                // SAFETY: the caller upholds the routine's documented
                // contract, which is exactly the generic function's.
                unsafe { super::$generic::<R>($($arg),*) }
            }
        }
        pub use self::$sname::$sname;

        #[doc(hidden)]
        pub mod $dname {
            #[allow(unused_imports)]
            use super::*;
            type R = f64;
            $(#[$m])*
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $dname($($arg: $ty),*) {
                let _zu = $crate::util::ZeroUpper;
                // SAFETY: as above.
                unsafe { super::$generic::<R>($($arg),*) }
            }
        }
        pub use self::$dname::$dname;
    };
}

pub(crate) use export;
