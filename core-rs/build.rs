//! Compresses the default face asset (`assets/canonical_face.json`, 38 KB of JSON) into raw DEFLATE in
//! `OUT_DIR` for `math/mesh.rs` to embed: the wasm module carried the text itself, a tenth of its data
//! section, and is held to a size budget (1.25 MB after wasm-opt). Inflated once, on first use, by the
//! same miniz_oxide the links use; the text and every result are unchanged.
use std::{env, fs, path::Path};

fn main() {
    let src = Path::new("assets/canonical_face.json");
    println!("cargo:rerun-if-changed={}", src.display());
    let text = fs::read(src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
    let packed = miniz_oxide::deflate::compress_to_vec(&text, 10);
    let out = Path::new(&env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("canonical_face.json.deflate");
    fs::write(&out, packed).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
}
