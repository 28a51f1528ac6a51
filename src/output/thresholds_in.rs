//! Reading a thresholds design back (`simulate.thresholds_file`): the
//! `/thresholds/delta` (or `/loop_k/thresholds/delta`) of an `etde
//! thresholds` output.

use super::H5Reader;
use crate::error::EtdeError;

/// The thresholds per loop type in the `etde thresholds` output at `path`,
/// for a job with `types` loop types (an error names
/// `simulate.thresholds_file`).
pub(crate) fn read_thresholds_file(path: &str, types: usize) -> Result<Vec<Vec<f64>>, EtdeError> {
    let err = |e: String| EtdeError::Invalid {
        key: "simulate.thresholds_file".into(),
        value: path.into(),
        allowed: format!("an etde thresholds output with /thresholds/delta ({e})"),
    };
    if !std::path::Path::new(path).is_file() {
        return Err(err("no such regular file".into()));
    }
    // HDF5's own error stack is long and internal: say what failed.
    let f = H5Reader::open(std::path::Path::new(path))
        .map_err(|_| err("it cannot be opened as an HDF5 file".into()))?;
    let read = |name: &str| -> Result<Vec<f64>, EtdeError> {
        f.f64s(name).map_err(|_| err(format!("it has no dataset /{name}")))
    };
    if types == 1 {
        if let Ok(v) = read("thresholds/delta") {
            return Ok(vec![v]);
        }
    }
    // The design must be for as many loop types as the job has.
    let mut in_file = 0;
    while f.has_dataset(&format!("loop_{}/thresholds/delta", in_file + 1)) {
        in_file += 1;
    }
    if in_file != types {
        return Err(err(format!(
            "it holds a design for {} loop type(s), the job has {types}",
            if in_file == 0 { 1 } else { in_file }
        )));
    }
    (1..=types).map(|k| read(&format!("loop_{k}/thresholds/delta"))).collect()
}
