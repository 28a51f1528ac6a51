//! HDF5 dimension scales (the high-level `H5DS` API of libhdf5_hl, linked
//! by `build.rs`): what netCDF readers (h5netcdf, xarray) read as named
//! dimensions.

use crate::error::EtdeError;

extern "C" {
    fn H5DSset_scale(dsid: i64, dimname: *const std::os::raw::c_char) -> i32;
    fn H5DSattach_scale(did: i64, dsid: i64, idx: std::os::raw::c_uint) -> i32;
}

fn fail(what: &str) -> EtdeError {
    EtdeError::Output { path: "(merged file)".into(), msg: format!("HDF5 dimension scales: {what} failed") }
}

/// Make `ds` a dimension scale named `name`.
pub(super) fn set_scale(ds: &hdf5::Dataset, name: &str) -> Result<(), EtdeError> {
    let c = std::ffi::CString::new(name).map_err(|_| fail("a name with a NUL byte"))?;
    // SAFETY: `ds.id()` is a valid open dataset id for the call; the
    // library lock of the hdf5 crate serialises the call.
    let rc = hdf5::sync::sync(|| unsafe { H5DSset_scale(ds.id(), c.as_ptr()) });
    if rc < 0 {
        return Err(fail(&format!("H5DSset_scale({name})")));
    }
    Ok(())
}

/// Attach the scale `scale` to axis `axis` of `ds`.
pub(super) fn attach(ds: &hdf5::Dataset, scale: &hdf5::Dataset, axis: usize) -> Result<(), EtdeError> {
    let idx = std::os::raw::c_uint::try_from(axis).map_err(|_| fail("an axis index"))?;
    // SAFETY: both ids are valid open datasets for the call; serialised.
    let rc = hdf5::sync::sync(|| unsafe { H5DSattach_scale(ds.id(), scale.id(), idx) });
    if rc < 0 {
        return Err(fail(&format!("H5DSattach_scale(axis {axis})")));
    }
    Ok(())
}
