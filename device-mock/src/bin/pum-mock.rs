fn main() {
    eprintln!("pum-mock: under construction");
    std::process::exit(2);
}
