/// A line to stderr, like `eprintln!`, that is lost rather than a panic when stderr is closed.
macro_rules! note {
    ($($arg:tt)*) => {
        brakeval::output::stdout::eprint_line(&format!($($arg)*))
    };
}

mod cli;
mod cmd;

fn main() {
    std::process::exit(cli::run());
}
