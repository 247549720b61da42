//! Codes of the interface enumerations. Each variant's integer code is written once, in the
//! enum's definition (`Variant = code`, through `coded_enum!`); [`Code`] reads it both ways.
//! The FMUs' Enumeration items, the variable tables' decoders and the serialised states use it.

/// An enumeration whose variants have fixed integer codes.
pub trait Code: Copy + 'static {
    /// Every variant, in the order of the definition.
    const ALL: &'static [Self];

    /// The variant's code.
    fn code(self) -> i32;

    /// The variant with this code (any integer type; None for a code no variant has).
    fn from_code<C: TryInto<i32>>(code: C) -> Option<Self> {
        let c = code.try_into().ok()?;
        Self::ALL.iter().copied().find(|v| v.code() == c)
    }
}

/// An enum with an explicit code on every variant, and its [`Code`] implementation: the
/// definition is written as usual inside the macro.
macro_rules! coded_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $($(#[$vmeta:meta])* $variant:ident = $code:literal),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $($(#[$vmeta])* $variant = $code),+
        }

        impl $crate::numeric::code::Code for $name {
            const ALL: &'static [Self] = &[$(Self::$variant),+];

            #[inline]
            fn code(self) -> i32 {
                self as i32
            }
        }
    };
}
pub(crate) use coded_enum;

#[cfg(test)]
mod tests {
    use super::*;

    coded_enum! {
        #[derive(Clone, Copy, Debug, PartialEq)]
        enum Three {
            A = 1,
            /// with a comment
            B = 2,
            C = 5,
        }
    }

    #[test]
    fn codes_read_both_ways() {
        assert_eq!(Three::ALL, &[Three::A, Three::B, Three::C]);
        for &v in Three::ALL {
            assert_eq!(Three::from_code(v.code()), Some(v));
        }
        assert_eq!(Three::from_code(5u32), Some(Three::C));
        assert_eq!(Three::from_code(5u8), Some(Three::C));
        assert_eq!(Three::from_code(3), None);
        assert_eq!(Three::from_code(u32::MAX), None);
        assert_eq!(Three::from_code(-1), None);
    }
}
