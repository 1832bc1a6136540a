fn main() {
    eprintln!("pum-bridge: under construction");
    std::process::exit(2);
}
