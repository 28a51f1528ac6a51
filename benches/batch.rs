#![allow(missing_docs)]
//! Batch benchmarks: one `thresholds` point (D = 12) on one thread beside
//! a whole `etde batch` process running 2,000 such points, the per-point
//! overhead (expansion + validation + id, part-file writing), and a whole
//! `etde merge` process over 10,000 points with the merged file's size
//! against the raw data it holds.
//! Run: `cargo bench --bench batch`; numbers in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use etde::batch::store::{write_part, PointResult, Status};
use etde::batch::{point, BatchCommand, Sweep};
use std::path::Path;
use std::time::Duration;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

fn sweep_2000() -> String {
    format!(
        "command = \"thresholds\"\nbase = \"{DATA}/threshold_example.toml\"\n[sweep]\n\
         \"system.A\" = {{ start = 1.1, stop = 1.6, num = 40 }}\n\
         \"policy.p_event\" = {{ start = 0.5, stop = 0.9, num = 50 }}\n"
    )
}

fn etde(args: &[&str], dir: &Path) {
    let st =
        std::process::Command::new(env!("CARGO_BIN_EXE_etde")).args(args).current_dir(dir).status().unwrap();
    assert!(st.success(), "etde {args:?}");
}

/// Bytes of the data a merged file holds (numbers and text), from its
/// datasets.
fn raw_bytes(path: &Path) -> u64 {
    fn walk(g: &hdf5::Group) -> u64 {
        let mut n = 0;
        for name in g.member_names().unwrap() {
            if let Ok(sub) = g.group(&name) {
                n += walk(&sub);
                continue;
            }
            let ds = g.dataset(&name).unwrap();
            n += match ds.dtype().unwrap().to_descriptor().unwrap() {
                hdf5::types::TypeDescriptor::VarLenUnicode => {
                    let v: Vec<hdf5::types::VarLenUnicode> = ds.read_raw().unwrap();
                    v.iter().map(|s| s.len() as u64).sum()
                }
                _ => (ds.size() * ds.dtype().unwrap().size()) as u64,
            };
        }
        n
    }
    walk(&hdf5::File::open(path).unwrap())
}

fn batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(5));
    // One point on one thread (its own inner parallelism included).
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let text = std::fs::read_to_string(format!("{DATA}/threshold_example.toml")).unwrap();
    g.bench_function("point_thresholds_D12_1thread", |b| {
        b.iter(|| one.install(|| point::run(BatchCommand::parse("thresholds").unwrap(), &text).unwrap()))
    });
    // The same 2,000-point sweep's single-point rate: every 20th point
    // (100, spread over the whole sweep), alone, one after the other on one
    // thread, in process.
    let sweep = Sweep::parse(&sweep_2000(), None).unwrap();
    let sample: Vec<String> = (0..2000).step_by(20).map(|i| sweep.point(i).unwrap().text).collect();
    g.bench_function("points_100_of_the_2000_one_by_one_1thread", |b| {
        b.iter(|| {
            one.install(|| {
                for t in &sample {
                    point::run(BatchCommand::parse("thresholds").unwrap(), t).unwrap();
                }
            })
        })
    });
    // Per-point overhead: expansion, validation and id of 100 points.
    g.bench_function("overhead_expand_validate_id_100_points", |b| {
        b.iter(|| {
            for i in 0..100 {
                let p = sweep.point(i).unwrap();
                point::validate(BatchCommand::parse("thresholds").unwrap(), &p.text).unwrap();
            }
        })
    });
    // Part-file writing, 64 points per file.
    let items = point::run(BatchCommand::parse("thresholds").unwrap(), &text).unwrap();
    let results: Vec<PointResult> = (0..64)
        .map(|k| PointResult {
            id: format!("{k:032x}"),
            status: Status::Done,
            error: String::new(),
            wall_s: 0.01,
            job: text.clone(),
            items: items.clone(),
        })
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let mut k = 0;
    g.bench_function("overhead_write_part_64_points", |b| {
        b.iter(|| {
            k += 1;
            write_part(&tmp.path().join(format!("part-{k}.h5")), &results).unwrap()
        })
    });
    // The whole CLI process: 2,000 points on 2 threads into a fresh folder.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), sweep_2000()).unwrap();
    let mut run = 0;
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("cli_batch_2000_points_2threads", |b| {
        b.iter(|| {
            run += 1;
            etde(&["-q", "batch", "s.toml", "-o", &format!("out{run}"), "--threads", "2"], dir.path())
        })
    });
    // Merge of 10,000 points (evolve, D = 6, no densities kept).
    std::fs::write(
        dir.path().join("m.toml"),
        format!(
            "command = \"evolve\"\nbase = \"{DATA}/majorization_example.toml\"\n[sweep]\n\
             \"system.A\" = {{ start = 0.5, stop = 2.5, num = 100 }}\n\
             \"network.busy\" = {{ start = 0.1, stop = 0.8, num = 100 }}\n\"output.densities\" = [\"none\"]\n"
        ),
    )
    .unwrap();
    etde(&["-q", "batch", "m.toml", "-o", "m10k"], dir.path());
    g.measurement_time(Duration::from_secs(30));
    g.bench_function("cli_merge_10000_points", |b| {
        b.iter(|| etde(&["-q", "merge", "m10k", "-o", "m.h5"], dir.path()))
    });
    g.finish();
    let merged = dir.path().join("m.h5");
    let size = std::fs::metadata(&merged).unwrap().len();
    let raw = raw_bytes(&merged);
    eprintln!(
        "merged 10,000 points: file {size} bytes, data {raw} bytes, ratio {:.3}",
        size as f64 / raw as f64
    );
    let merged2k = dir.path().join("m2k.h5");
    etde(&["-q", "merge", "out1", "-o", merged2k.to_str().unwrap()], dir.path());
    let (size, raw) = (std::fs::metadata(&merged2k).unwrap().len(), raw_bytes(&merged2k));
    eprintln!(
        "merged 2,000 thresholds points: file {size} bytes, data {raw} bytes, ratio {:.3}",
        size as f64 / raw as f64
    );
}

criterion_group!(benches, batch);
criterion_main!(benches);
