//! The `ooi` command: a thin shell over the library ([`ooi::cli`]).

fn main() -> std::process::ExitCode {
    ooi::cli::main()
}
