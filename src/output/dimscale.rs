//! HDF5 dimension scales (the high-level `H5DS` API of libhdf5_hl, linked
//! by `build.rs`): what netCDF readers (h5netcdf, xarray) read as named
//! dimensions.

extern "C" {
    fn H5DSset_scale(dsid: i64, dimname: *const std::os::raw::c_char) -> i32;
    fn H5DSattach_scale(did: i64, dsid: i64, idx: std::os::raw::c_uint) -> i32;
    fn H5DSis_scale(did: i64) -> i32;
    fn H5DSget_num_scales(did: i64, idx: std::os::raw::c_uint) -> i32;
    fn H5DSiterate_scales(
        did: i64,
        dim: std::os::raw::c_uint,
        idx: *mut std::os::raw::c_int,
        visitor: extern "C" fn(i64, std::os::raw::c_uint, i64, *mut std::ffi::c_void) -> i32,
        visitor_data: *mut std::ffi::c_void,
    ) -> i32;
    fn H5DSget_scale_name(did: i64, name: *mut std::os::raw::c_char, size: usize) -> isize;
}

/// The name of the scale `dsid` (its `NAME` attribute), or "".
fn scale_name(dsid: i64) -> String {
    // SAFETY: `dsid` is a valid open dataset id (HDF5 hands it to the
    // visitor, or the caller holds it); the buffer is as long as we say.
    let n = unsafe { H5DSget_scale_name(dsid, std::ptr::null_mut(), 0) };
    let Ok(len) = usize::try_from(n) else { return String::new() };
    let mut buf = vec![0u8; len + 1];
    // SAFETY: as above, with a buffer of len + 1 bytes.
    let m = unsafe { H5DSget_scale_name(dsid, buf.as_mut_ptr().cast(), buf.len()) };
    if m < 0 {
        return String::new();
    }
    buf.truncate(len);
    String::from_utf8_lossy(&buf).into_owned()
}

extern "C" fn first_scale(
    _did: i64,
    _dim: std::os::raw::c_uint,
    dsid: i64,
    data: *mut std::ffi::c_void,
) -> i32 {
    // SAFETY: `data` is the `&mut String` that `names` passes.
    let out = unsafe { &mut *data.cast::<String>() };
    *out = scale_name(dsid);
    1 // stop at the first scale of the axis
}

/// The dimension names of `ds`'s axes (`rank` of them): a scale's own
/// name for a scale, else the first scale attached to each axis ("" for
/// none); empty for a scalar.
pub(super) fn names(ds: &hdf5::Dataset, rank: usize) -> Vec<String> {
    if rank == 0 {
        return Vec::new();
    }
    hdf5::sync::sync(|| {
        let did = ds.id();
        // SAFETY: `did` is a valid open dataset id; serialised by the
        // hdf5 crate's lock.
        if unsafe { H5DSis_scale(did) } > 0 {
            let mut v = vec![String::new(); rank];
            v[0] = scale_name(did);
            return v;
        }
        (0..rank)
            .map(|axis| {
                let Ok(idx) = std::os::raw::c_uint::try_from(axis) else { return String::new() };
                // SAFETY: as above.
                if unsafe { H5DSget_num_scales(did, idx) } <= 0 {
                    return String::new();
                }
                let mut name = String::new();
                // SAFETY: as above; the visitor writes `name` only.
                unsafe {
                    H5DSiterate_scales(
                        did,
                        idx,
                        std::ptr::null_mut(),
                        first_scale,
                        (&mut name as *mut String).cast(),
                    )
                };
                name
            })
            .collect()
    })
}

fn fail(what: &str) -> String {
    format!("HDF5 dimension scales: {what} failed")
}

/// Make `ds` a dimension scale named `name`.
pub(super) fn set_scale(ds: &hdf5::Dataset, name: &str) -> Result<(), String> {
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
pub(super) fn attach(ds: &hdf5::Dataset, scale: &hdf5::Dataset, axis: usize) -> Result<(), String> {
    let idx = std::os::raw::c_uint::try_from(axis).map_err(|_| fail("an axis index"))?;
    // SAFETY: both ids are valid open datasets for the call; serialised.
    let rc = hdf5::sync::sync(|| unsafe { H5DSattach_scale(ds.id(), scale.id(), idx) });
    if rc < 0 {
        return Err(fail(&format!("H5DSattach_scale(axis {axis})")));
    }
    Ok(())
}
