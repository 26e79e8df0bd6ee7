//! The one registry of basis and encoding names.
//!
//! [`crate::basis::Basis::from_name`] and [`crate::encoding::Encoding::from_name`] accept
//! exactly the families listed in [`FAMILIES`]; their error messages and the command
//! line's help text are generated from it, so the lists cannot drift apart. Adding a
//! name: one arm in the parser (`basis.rs` or `encoding.rs`) and one entry here.

/// Largest SH order accepted by name (`sh1`..`sh30`).
pub const MAX_SH_ORDER: usize = 30;

/// Largest SH order probe data may be stored in (what the engine formats and the
/// convention conversions handle): `sh1`..`sh9`.
pub const MAX_STORED_SH_ORDER: usize = 9;

/// One family of names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Family {
    /// The name, or its pattern (`sgN:LAMBDA`); `shN` is shown as a range.
    pub pattern: &'static str,
    /// A scalar basis (every basis is also an RGB encoding); `false`: a colour encoding
    /// built on several bases (`ad-ycocg`).
    pub basis: bool,
}

const fn basis(pattern: &'static str) -> Family {
    Family {
        pattern,
        basis: true,
    }
}

const fn encoding(pattern: &'static str) -> Family {
    Family {
        pattern,
        basis: false,
    }
}

/// Every family, in the order help texts list them.
pub const FAMILIES: &[Family] = &[
    basis("shN"),
    basis("ambient-cube"),
    basis("sgN"),
    basis("sgN:LAMBDA"),
    basis("ad-linear"),
    basis("ad-linear-sbb"),
    basis("ad-cos2"),
    basis("ad-rbf"),
    basis("ad-rbf-talk"),
    basis("ad-rgb"),
    encoding("ad-ycocg"),
    encoding("ad-ycocg-sbb"),
];

/// The two colour encodings that are not a single basis.
pub const YCOCG: &str = "ad-ycocg";
/// See [`YCOCG`]: chroma on the unnormalised barycentrics.
pub const YCOCG_SBB: &str = "ad-ycocg-sbb";

fn list(max_sh: usize, encodings: bool) -> String {
    FAMILIES
        .iter()
        .filter(|f| f.basis || encodings)
        .map(|f| match f.pattern {
            "shN" => format!("sh1..sh{max_sh}"),
            p => p.to_string(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The names [`crate::basis::Basis::from_name`] accepts, comma separated.
pub fn basis_names() -> String {
    list(MAX_SH_ORDER, false)
}

/// The names [`crate::encoding::Encoding::from_name`] accepts, comma separated.
pub fn encoding_names() -> String {
    list(MAX_SH_ORDER, true)
}

/// The encodings probe data may be stored in (SH up to [`MAX_STORED_SH_ORDER`]), comma
/// separated: the targets of `convert` and `pack`.
pub fn stored_encoding_names() -> String {
    list(MAX_STORED_SH_ORDER, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encoding::Encoding;

    /// An example name of each family, parsed by the parsers the registry describes:
    /// a family listed here and refused there (or the reverse) fails.
    #[test]
    fn every_family_parses_and_nothing_else_does() {
        for f in FAMILIES {
            let example = f
                .pattern
                .replace("shN", "sh4")
                .replace("sgN", "sg7")
                .replace("LAMBDA", "3.5");
            let e = Encoding::from_name(&example);
            assert!(e.is_ok(), "{example}: {e:?}");
            assert_eq!(
                crate::basis::Basis::from_name(&example).is_ok(),
                f.basis,
                "{example}"
            );
        }
        for bad in ["sh0", "sh31", "sg0", "sg5:-1", "ad-ycocg2", "ambient"] {
            assert!(Encoding::from_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn lists_name_every_family() {
        let all = encoding_names();
        assert!(all.starts_with("sh1..sh30, ambient-cube"), "{all}");
        assert!(all.ends_with("ad-ycocg, ad-ycocg-sbb"), "{all}");
        assert!(!basis_names().contains("ycocg"));
        assert!(stored_encoding_names().starts_with("sh1..sh9, "));
    }
}
