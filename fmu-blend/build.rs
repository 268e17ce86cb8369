fn main() {
    model_description::build_script();
}
