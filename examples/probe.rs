use std::path::Path;
use std::time::Instant;
use vbi_study::case::resolve;
use vbi_study::solve::monte_carlo::simulate;
use vbi_study::solve::{Method, solve_chunk};
fn main() {
    let doc = vbi_study::study::load(Path::new("studies/paper-monte-carlo.yaml"))
        .unwrap()
        .doc;
    let r = resolve(&doc);
    let obs = r.observables();
    let f = &r.freqs.hz[..64];
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = Instant::now();
        for c in f.chunks(32) {
            std::hint::black_box(solve_chunk(
                &r.system,
                &r.schedule,
                c,
                &obs,
                Method::Exact,
                None,
            ));
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!("exact: {:.1} ms for 64 freqs", best * 1e3);
    let mc = r.monte_carlo.as_ref().unwrap();
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = Instant::now();
        std::hint::black_box(simulate(
            &r.system,
            &r.schedule,
            &obs,
            &mc.components,
            mc.seed,
            0..64,
            mc.run_in,
        ));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    println!("mc: {:.1} ms for 64 samples", best * 1e3);
}
