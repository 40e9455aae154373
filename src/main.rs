fn main() {
    let p = std::env::args().nth(1).unwrap();
    let s = std::fs::read_to_string(p).unwrap();
    match aro::syntax::parse(0, &s) { Ok(m) => println!("{:?}", m.items), Err(e) => println!("{e:?}") }
}
