//! Link libhdf5_hl (dimension scales, `H5DS*`) from the folder where
//! pkg-config finds HDF5 (the `hdf5` crate links libhdf5 itself; with the
//! `static-hdf5` feature hdf5-sys links both, built from source), and
//! record the commit the binary is built from (`etde --version`).

fn main() {
    commit();
    if std::env::var_os("CARGO_FEATURE_STATIC_HDF5").is_some() {
        // hdf5-sys links the high-level library it built from source.
        return;
    }
    println!("cargo:rerun-if-env-changed=HDF5_DIR");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    if let Ok(dir) = std::env::var("HDF5_DIR") {
        println!("cargo:rustc-link-search=native={dir}/lib");
    } else if let Ok(lib) = pkg_config::Config::new().cargo_metadata(false).probe("hdf5") {
        for p in lib.link_paths {
            println!("cargo:rustc-link-search=native={}", p.display());
        }
    }
    println!("cargo:rustc-link-lib=dylib=hdf5_hl");
}

/// `ETDE_GIT_COMMIT`: the short commit hash of the checkout, or `unknown`
/// outside one (a source archive).
fn commit() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let hash = git(&["rev-parse", "--short=12", "HEAD"]).filter(|h| !h.is_empty());
    println!("cargo:rustc-env=ETDE_GIT_COMMIT={}", hash.as_deref().unwrap_or("unknown"));
    // A new commit moves HEAD's ref (or HEAD itself when detached).
    let mut watch = vec![".git/HEAD".to_string()];
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watch.push(format!(".git/{r}"));
    }
    for p in watch.iter().filter(|p| std::path::Path::new(p.as_str()).exists()) {
        println!("cargo:rerun-if-changed={p}");
    }
}
