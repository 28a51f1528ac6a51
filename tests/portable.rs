//! The self-contained binary (`./dev.sh static`: HDF5 compiled in, the
//! `static-hdf5` feature) against this dynamically linked build: no shared
//! HDF5 in its `ldd`, and every `data/` example gives the same results bit
//! for bit (run-time figures aside). Runs where `ETDE_STATIC_BIN` names the
//! static binary (`./dev.sh portable` sets it; CI runs it); skips elsewhere.

mod common;

use std::path::Path;

fn run(bin: &str, dir: &Path, args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(bin).args(args).current_dir(dir).output().expect("run etde");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn the_static_binary_gives_the_dynamic_builds_bits_on_every_example() {
    let Ok(stat) = std::env::var("ETDE_STATIC_BIN") else {
        common::skip("static", "ETDE_STATIC_BIN does not name a static build (./dev.sh portable sets it)");
        return;
    };
    let ldd = std::process::Command::new("ldd").arg(&stat).output().expect("ldd");
    let libs = String::from_utf8_lossy(&ldd.stdout).into_owned();
    assert!(!libs.to_lowercase().contains("hdf5"), "the static binary links a shared HDF5:\n{libs}");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let dir = tempfile::tempdir().unwrap();
    let mut compared = 0;
    let mut names: Vec<_> = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    names.sort();
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let Some(cmd) = common::command_for(&name) else { continue };
        let job = path.to_str().unwrap();
        let mut dumps = Vec::new();
        for (k, bin) in [env!("CARGO_BIN_EXE_etde"), stat.as_str()].iter().enumerate() {
            let out = dir.path().join(format!("{name}.{k}.h5"));
            let (code, err) = run(bin, dir.path(), &[cmd, job, "-q", "-o", out.to_str().unwrap()]);
            assert_eq!(code, 0, "{cmd} {name} with {bin}: {err}");
            dumps.push(common::results_of(&out));
        }
        assert!(!dumps[0].is_empty(), "{name}: nothing compared");
        assert_eq!(dumps[0].keys().collect::<Vec<_>>(), dumps[1].keys().collect::<Vec<_>>(), "{name}");
        for (ds, v) in &dumps[0] {
            assert_eq!(
                Some(v),
                dumps[1].get(ds),
                "{name}: {ds} differs between the dynamic and the static build"
            );
        }
        compared += 1;
    }
    assert!(compared >= 10, "{compared} examples compared");
}
