//! Enums chosen by name (on the command line, in presets): one definition of `Display` and
//! `FromStr` over a type's `ALL` and `name()`, so every such enum parses and prints alike.

/// `Display` and `FromStr` for an enum with `const ALL` and `fn name(self) -> &'static str`;
/// an unknown name is an error that lists the known ones. Exported for the other arbor crates'
/// enums.
#[macro_export]
macro_rules! named_enum {
    ($ty:ty, $what:literal) => {
        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|x| x.name() == s)
                    .ok_or_else(|| {
                        let known: Vec<&str> = Self::ALL.iter().map(|x| x.name()).collect();
                        format!(
                            concat!("unknown ", $what, " `{}`; known: {}"),
                            s,
                            known.join(", ")
                        )
                    })
            }
        }
    };
}
