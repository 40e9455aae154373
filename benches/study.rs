//! A Monte-Carlo study on the generated 30-unit train (three interacting recycles, two design
//! specs): the cost per sample warm-started (each solve from the previous one of its chunk, as
//! studies run) and cold (each from nothing), on one thread and on two. The baseline, timed in
//! the same run, is one cold solve of the same flowsheet. Medians over the repeats;
//! `cargo bench --bench study`.

use aro::flowsheet::{self, thermo::Thermo, Options};
use aro::study::{self, Runner, Shard};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

const RUNS: usize = 256;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats = 5;
    let mut text = aro::driver::bench::generated_flowsheet(822.0);
    text += &format!(
        "
study mc on train {{
  sample feed.molar_flow ~ normal(mean: 822 kmol/h, rsd: 2 %)
  sample H17.T_out ~ uniform(lo: 590 K, hi: 610 K)
  report conversion
  runs = {RUNS}
}}
"
    );
    let c = aro::driver::check(
        &[(Path::new("train.aro").to_path_buf(), text)],
        Path::new("stdlib"),
        &aro::driver::RealFs,
    );
    assert!(
        c.errors.is_empty(),
        "{}",
        aro::diagnostics::render(&c.sources, &c.errors, false)
    );
    let m = c.model;
    let fs = &m.flowsheets[0];
    let th = Thermo::new(&m.components);
    let opt = Options::for_flowsheet(fs);
    let base: Vec<f64> = (0..repeats * 3)
        .map(|_| {
            let t = Instant::now();
            let s = flowsheet::solve(&m, fs, &th, &opt, None).expect("solves");
            assert!(s.converged);
            t.elapsed().as_secs_f64()
        })
        .collect();
    let t_base = median(base);
    println!(
        "baseline: one cold solve of the 30-unit train: median {:.3} ms",
        t_base * 1e3
    );
    let st = &m.studies[0];
    let mut warm_one = 0.0;
    for (label, warm, threads) in [
        ("warm, 1 thread ", true, 1),
        ("cold, 1 thread ", false, 1),
        ("warm, 2 threads", true, 2),
        ("cold, 2 threads", false, 2),
    ] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        let mut runner = Runner::new(&m, st).expect("base point converges");
        runner.warm_start = warm;
        let mut times = Vec::new();
        let mut evals = 0;
        for _ in 0..repeats {
            let t = Instant::now();
            let r = pool.install(|| study::run(&runner, Shard::ALL, &BTreeMap::new(), &|_| {}));
            times.push(t.elapsed().as_secs_f64());
            assert!(r.failures.is_empty());
            evals = r.records.iter().map(|x| x.unit_evaluations).sum::<usize>() / RUNS;
        }
        let per = median(times) / RUNS as f64;
        if warm && threads == 1 {
            warm_one = per;
        }
        println!(
            "{label}: {:.3} ms per sample ({:.3} x the baseline, {evals} unit evaluations per sample){}",
            per * 1e3,
            per / t_base,
            if threads == 2 && warm {
                format!(", speed-up on 2 threads {:.2}", warm_one / per)
            } else {
                String::new()
            }
        );
    }
}
