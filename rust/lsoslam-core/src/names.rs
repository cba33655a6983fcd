//! Enums chosen by name (from Python, the command line, a config): one list per enum gives
//! both the parser and the names, so the accepted strings are written once.

/// An enum chosen by name.
pub trait Named: std::str::FromStr<Err = crate::error::Error> + Copy {
    /// Every accepted name, in declaration order.
    const NAMES: &'static [&'static str];
    /// The name [`std::str::FromStr`] reads for this value.
    fn name(self) -> &'static str;
}

/// Implements [`Named`] and `FromStr` for a fieldless enum from one
/// `Variant => "name"` list; a wrong name is an [`crate::Error::InvalidParameter`] for
/// `$param` listing the names.
macro_rules! named_enum {
    ($ty:ty, $param:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl crate::names::Named for $ty {
            const NAMES: &'static [&'static str] = &[$($name),+];

            fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name),+
                }
            }
        }

        impl std::str::FromStr for $ty {
            type Err = crate::error::Error;
            fn from_str(s: &str) -> crate::error::Result<Self> {
                match s {
                    $($name => Ok(Self::$variant),)+
                    other => Err(crate::error::Error::param(
                        $param,
                        format!(
                            "one of {}",
                            <Self as crate::names::Named>::NAMES
                                .iter()
                                .map(|n| format!("{n:?}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                        format!("{other:?}"),
                    )),
                }
            }
        }
    };
}

pub(crate) use named_enum;

/// The accepted names of `T`, quoted and comma-separated (for messages).
pub fn quoted<T: Named>() -> String {
    T::NAMES
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}
