//! Enums chosen by name (from Python, the command line, a config): one list per enum gives
//! both the parser and the names, so the accepted strings are written once.

/// Implements `name()`, `NAMES` and `FromStr` for a fieldless enum from one
/// `Variant => "name"` list; a wrong name is an [`crate::Error::InvalidParameter`] for
/// `$param` listing the names.
macro_rules! named_enum {
    ($ty:ty, $param:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every accepted name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name [`std::str::FromStr`] reads for this value.
            pub fn name(self) -> &'static str {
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
                            Self::NAMES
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
