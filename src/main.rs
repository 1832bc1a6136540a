fn main() -> std::process::ExitCode {
    pum_bridge::cli::main()
}
