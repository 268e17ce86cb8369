// The FMU's logger is printf-style and C-variadic: defining a variadic function is not stable
// Rust, so a few lines of C format the message before it reaches Rust.
fn main() {
    println!("cargo::rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .compile("fmi_import_logger");
}
