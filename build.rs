//! Link libhdf5_hl (dimension scales, `H5DS*`) from the folder where
//! pkg-config finds HDF5 (the `hdf5` crate links libhdf5 itself).

fn main() {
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
