mod cli;
mod cmd;

fn main() {
    std::process::exit(cli::run());
}
