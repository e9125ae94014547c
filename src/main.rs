fn main() {
    std::process::exit(pyrolight::cli::main());
}
