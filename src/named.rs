//! Closed sets of named options (an environment, a policy, a backend
//! choice): the names scene files, result rows, configurations and command
//! lines use, parsed with [`FromStr`](std::str::FromStr) and listed with
//! [`Named::ALL`], so a front end (the command line, Python) offers them
//! without the library knowing it.

use crate::{Error, Result};

/// An option of a closed set, known by name.
pub trait Named: Sized + Copy + Eq + 'static {
    /// What an option of the set is, for error messages ("environment").
    const WHAT: &'static str;
    /// Every option, in the order lists show them.
    const ALL: &'static [Self];

    /// The option's name.
    fn name(self) -> &'static str;

    /// The option's doc comment, verbatim (one `\n`-ended line each).
    fn doc(self) -> &'static str;

    /// The first paragraph of [`Named::doc`] on one line, without its final
    /// full stop or rustdoc's link brackets: a one-line help text.
    fn summary(self) -> String {
        let paragraph: Vec<&str> =
            self.doc().lines().map(str::trim).skip_while(|l| l.is_empty()).take_while(|l| !l.is_empty()).collect();
        let line = paragraph.join(" ").replace("[`", "`").replace("`]", "`");
        line.strip_suffix('.').map(str::to_string).unwrap_or(line)
    }

    /// The option called `name`, or an error naming the set and listing its options.
    fn from_name(name: &str) -> Result<Self> {
        Self::ALL.iter().copied().find(|o| o.name() == name).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|o| o.name()).collect();
            let list = match names.split_last() {
                Some((last, [])) => last.to_string(),
                Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
                None => String::new(),
            };
            Error::invalid(Self::WHAT, format!("'{name}' is not {list}"))
        })
    }
}

/// Defines an enum of named options and implements [`Named`],
/// [`FromStr`](std::str::FromStr), [`Display`](std::fmt::Display) and serde
/// (by the same names) for it, with `Debug`, `Clone`, `Copy`, `PartialEq`,
/// `Eq` and `Hash`:
///
/// ```ignore
/// named_enum! {
///     "policy";
///     /// The policies of the paper.
///     pub enum PolicyKind {
///         /// AVPLUG (§IV).
///         Avplug = "avplug",
///     }
/// }
/// ```
macro_rules! named_enum {
    (
        $what:literal;
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $(
                $(#[$($vattr:tt)*])*
                $variant:ident = $label:literal
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
        $vis enum $name {
            $( $(#[$($vattr)*])* #[serde(rename = $label)] $variant ),+
        }

        impl $name {
            /// Every option, in the order lists show them.
            pub const ALL: &'static [Self] = &[$($name::$variant),+];

            /// The option's name.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $label),+
                }
            }
        }

        impl $crate::named::Named for $name {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = $name::ALL;

            fn name(self) -> &'static str {
                $name::name(self)
            }

            fn doc(self) -> &'static str {
                match self {
                    $($name::$variant => $crate::named::named_enum!(@doc $([$($vattr)*])*)),+
                }
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::Error;
            fn from_str(s: &str) -> $crate::Result<Self> {
                <Self as $crate::named::Named>::from_name(s)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::named::Named::name(*self))
            }
        }
    };
    (@doc) => { "" };
    (@doc [doc = $doc:literal] $($rest:tt)*) => {
        concat!($doc, "\n", $crate::named::named_enum!(@doc $($rest)*))
    };
    (@doc [$($other:tt)*] $($rest:tt)*) => {
        $crate::named::named_enum!(@doc $($rest)*)
    };
}

pub(crate) use named_enum;

#[cfg(test)]
mod tests {
    use super::*;

    named_enum! {
        "colour";
        /// Colours.
        #[derive(Default)]
        enum Colour {
            /// Red, the
            /// first ([`Colour::LightBlue`] is second).
            ///
            /// More about red.
            #[default]
            Red = "red",
            LightBlue = "light-blue",
        }
    }

    #[test]
    fn names_parse_display_and_summarise() {
        assert_eq!(Colour::ALL, &[Colour::Red, Colour::LightBlue]);
        assert_eq!("light-blue".parse::<Colour>().unwrap(), Colour::LightBlue);
        assert_eq!(Colour::LightBlue.to_string(), "light-blue");
        assert_eq!(Colour::Red.summary(), "Red, the first (`Colour::LightBlue` is second)");
        assert_eq!(Colour::LightBlue.summary(), "");
        assert_eq!(Colour::default(), Colour::Red);
        assert_eq!(serde_json::to_string(&Colour::LightBlue).unwrap(), "\"light-blue\"");
        assert_eq!(serde_json::from_str::<Colour>("\"red\"").unwrap(), Colour::Red);
        let e = "green".parse::<Colour>().unwrap_err().to_string();
        assert!(e.contains("colour") && e.contains("'green' is not red or light-blue"), "{e}");
    }
}
