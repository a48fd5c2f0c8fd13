//! What every command's clap `Args` shares beyond its flags: the defaults without a command line.

/// `A` as clap parses `NAME` with no flags: the command line's defaults. The Python package
/// starts from these and sets what it is given, so a default lives only in the flag's
/// declaration.
///
/// # Panics
/// If `A` has a required flag: a bug in the command's declaration, caught by its tests.
pub fn defaults<A: clap::Args + clap::FromArgMatches>(name: &'static str) -> A {
    let matches = A::augment_args(clap::Command::new(name))
        .try_get_matches_from([name])
        .unwrap_or_else(|e| panic!("`{name}` parses without flags: {e}"));
    A::from_arg_matches(&matches).unwrap_or_else(|e| panic!("`{name}`'s defaults: {e}"))
}
