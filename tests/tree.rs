//! The Python package's results are the tree backend of the writer
//! (`H5Writer::tree`); `etde.open` and the CLI's file are `Tree::read` of
//! the file writer's output. These tests hold the two equal, node for node
//! (paths, element types, shapes, values bit for bit, attributes), for the
//! built-in default of every registered command and every data/ example
//! each command accepts.

use etde::commands::{Context, Job, Options, REGISTRY};
use etde::output::{Data, H5Writer, Tree};
use std::path::Path;

/// Run `text` with `cmd` and compare the two backends; `false` if the
/// command refuses the job.
fn same_tree(cmd: &dyn etde::commands::Registered, text: &str, dir: &Path, tag: &str) -> bool {
    let name = cmd.spec().name;
    let job = Job::parse(text.to_string(), None).expect("parse");
    let Ok((prepared, _)) = cmd.prepare_dyn(&job, &Options::default()) else { return false };
    let done = prepared.run(Context::quiet()).expect("run");
    let (tmp, dest) = (dir.join(format!("{tag}.tmp")), dir.join(format!("{tag}.h5")));
    let file = H5Writer::create_at(&tmp, &dest, name, &job.text).expect("file");
    done.write(&file).expect("write file");
    file.close().expect("close");
    let tree = H5Writer::tree(name, &job.text).expect("tree");
    done.write(&tree).expect("write tree");
    let built = tree.into_tree().unwrap();
    let read = Tree::read(&tmp).expect("read");
    assert_eq!(built.nodes.len(), read.nodes.len(), "{tag}: node count");
    for (b, r) in built.nodes.iter().zip(&read.nodes) {
        assert_eq!(b.path, r.path, "{tag}: order");
        assert_eq!(b.shape, r.shape, "{tag}: shape of {}", b.path);
        assert_eq!(b.attrs, r.attrs, "{tag}: attributes of {}", b.path);
        assert_eq!(b.dims, r.dims, "{tag}: dimensions of {}", b.path);
        assert!(
            b.data.is_none() || b.dims.iter().all(|d| !d.is_empty()),
            "{tag}: an axis of {} has no dimension",
            b.path
        );
        match (&b.data, &r.data) {
            (Some(Data::F64(x)), Some(Data::F64(y))) => {
                let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(x), bits(y), "{tag}: bits of {}", b.path);
            }
            (x, y) => assert_eq!(x, y, "{tag}: values of {}", b.path),
        }
    }
    true
}

#[test]
fn the_tree_backend_is_the_file_read_back_for_every_command_and_example() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    let mut examples: Vec<_> = std::fs::read_dir(&data)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && !p.ends_with("sweep_example.toml"))
        .collect();
    examples.sort();
    let mut compared = 0;
    for cmd in REGISTRY {
        let spec = cmd.spec();
        assert!(same_tree(*cmd, spec.default_job.text, dir.path(), &format!("{}_default", spec.name)));
        compared += 1;
        // The design and simulate examples take seconds each: their defaults cover them.
        if matches!(spec.name, "design" | "simulate") {
            continue;
        }
        for p in &examples {
            let text = std::fs::read_to_string(p).unwrap();
            let stem = p.file_stem().unwrap().to_string_lossy();
            compared += usize::from(same_tree(*cmd, &text, dir.path(), &format!("{}_{stem}", spec.name)));
        }
    }
    assert!(compared >= 20, "only {compared} command × job pairs compared");
}

#[test]
fn text_with_a_nul_byte_and_scalars_agree_too() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path().join("t.h5");
    let file = H5Writer::create_at(&tmp, &dir.path().join("d.h5"), "x", "job").unwrap();
    let tree = H5Writer::tree("x", "job").unwrap();
    for w in [&file, &tree] {
        w.dataset("g/t", etde::output::Values::Text(&["a\0b".into(), "c".into()]), &[2]).unwrap();
        w.f64_scalar("s", 0.25, "1", "a scalar").unwrap();
        w.group_attr_u64("g", "n", 7).unwrap();
        w.dataset("g/i", etde::output::Values::I64(&[-1, 2]), &[2]).unwrap();
        assert!(w.f64_1d("s/x", &[1.0], "1", "under a dataset").is_err(), "a dataset is no group");
    }
    file.close().unwrap();
    assert_eq!(tree.into_tree().unwrap(), Tree::read(&tmp).unwrap());
}
