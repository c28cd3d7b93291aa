// Temporary: dumps MiniLM embeddings of texts given one per line on stdin, as JSON lines.
use std::io::BufRead;
fn main() {
    let e = spots_reason::Embedder::from_default_location().unwrap();
    for line in std::io::stdin().lock().lines() {
        let t = line.unwrap();
        let v = e.embed(&t).unwrap();
        let v: Vec<f32> = v.to_vec();
        println!("{}", serde_json::to_string(&(t, v)).unwrap());
    }
}
