#!/usr/bin/env bash
# etde set-up and entry points. On a fresh Debian machine with Rust:
#   ./dev.sh run    build etde and run `etde evolve` on its built-in default
#   ./dev.sh test   build and run the whole test suite: the Rust tests, then
#                   the Python package built as a wheel (maturin), installed
#                   into a throwaway virtual environment, and its pytest suite
#   ./dev.sh python install the Python package `etde` into the current
#                   Python environment (pip install .; needs Rust and HDF5)
#   ./dev.sh static build a self-contained `etde` (HDF5 compiled in from its
#                   sources; needs a C compiler and cmake, which it installs
#                   with pip when missing) into target/static/release/etde
#   ./dev.sh wheel  build the portable Python wheel (HDF5 inside, manylinux,
#                   abi3) into target/wheels
#   ./dev.sh portable  both, then check them: no libhdf5 in `ldd`, the static
#                   binary's outputs bit for bit the dynamic build's, and the
#                   wheel's tests in a fresh venv with no system HDF5 loaded
#   ./dev.sh deps   only install the system libraries (HDF5, pkg-config)
#   ./dev.sh cluster-deps   Slurm + munge (for the Slurm test) and xarray +
#                   h5netcdf (for the merged-file reading test); optional
# Extra arguments after `run` go to `etde evolve` (e.g. ./dev.sh run data/x.toml -o x.h5).
set -euo pipefail
cd "$(dirname "$0")"

deps() {
    if command -v pkg-config >/dev/null 2>&1 && pkg-config --exists hdf5; then
        return 0
    fi
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "dev.sh: installing libhdf5-dev and pkg-config with apt-get" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libhdf5-dev pkg-config >/dev/null
    else
        echo "dev.sh: etde needs the HDF5 C library and pkg-config." >&2
        echo "        On Debian/Ubuntu: sudo apt-get install -y libhdf5-dev pkg-config" >&2
        exit 1
    fi
}

cluster_deps() {
    if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
            echo "dev.sh: installing slurm-wlm and munge with apt-get" >&2
            apt-get update -qq
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
        else
            echo "dev.sh: the Slurm test needs root and Debian's slurm-wlm and munge" >&2
            exit 1
        fi
    fi
    if ! python3 -c "import xarray, h5netcdf, h5py" >/dev/null 2>&1; then
        echo "dev.sh: installing xarray, h5netcdf and h5py with pip (optional: the xarray test skips without them)" >&2
        python3 -m pip install -q xarray h5netcdf h5py >/dev/null 2>&1 || echo "dev.sh: pip could not install xarray/h5netcdf/h5py" >&2
    fi
}

# The Python suite against the installed wheel, in a throwaway venv
# (packages from PyPI; pip's cache makes a rerun quick).
# The Rust tests that skipped (tests/common::skip appends `what: why` to
# the log): printed and counted; with ETDE_EXPECTED_SKIPS (comma-separated
# names, set by .ci/run) a skip of another name fails the run.
report_skips() {
    local log="$1" n bad
    n="$(wc -l < "$log")"
    echo "dev.sh: $n Rust test(s) skipped" >&2
    sed 's/^/dev.sh:   skipped /' "$log" >&2
    if [ -n "${ETDE_EXPECTED_SKIPS+x}" ]; then
        bad="$(cut -d: -f1 "$log" | grep -vxF -e "" $(printf -- '-e %s ' ${ETDE_EXPECTED_SKIPS//,/ }) || true)"
        if [ -n "$bad" ]; then
            echo "dev.sh: unexpected skips: $(echo $bad) (ETDE_EXPECTED_SKIPS=$ETDE_EXPECTED_SKIPS)" >&2
            rm -f "$log"
            exit 1
        fi
    fi
    rm -f "$log"
}

python_tests() {
    local tmp
    tmp="$(mktemp -d)"
    trap 'rm -rf "$tmp"' RETURN
    echo "dev.sh: building the Python wheel and testing it in a throwaway venv ($tmp)" >&2
    python3 -m venv "$tmp/venv"
    "$tmp/venv/bin/python" -m pip install -q --disable-pip-version-check \
        "maturin>=1.9,<2" numpy xarray h5netcdf h5py pytest tqdm matplotlib nbclient nbformat ipykernel
    # --auditwheel skip: the wheel links this machine's HDF5 library (it is
    # built for this machine, not for PyPI; no patchelf needed).
    "$tmp/venv/bin/maturin" build --release --quiet --auditwheel skip --interpreter "$tmp/venv/bin/python" -o "$tmp/wheels"
    "$tmp/venv/bin/python" -m pip install -q --disable-pip-version-check "$tmp"/wheels/etde-*.whl
    # From the temp folder, `import etde` can only find the installed wheel.
    (cd "$tmp" && "$tmp/venv/bin/python" -c "import etde, sys; print('dev.sh: testing etde', etde.__version__, 'from', etde.__file__, file=sys.stderr)")
    ETDE_BIN="$PWD/target/release/etde" ETDE_EXPECT_INSTALLED=1 MPLBACKEND=Agg \
        "$tmp/venv/bin/python" -m pytest python/tests -q -rs -p no:cacheprovider
}

# cmake >= 3.26 (and a build tool) for the HDF5 source build: cmake on
# PATH if new enough, else from pip into target/cmake-venv (Debian 12's
# cmake, 3.25, is too old for HDF5 1.14); ninja from pip too where there is
# no make (Debian's gcc does not bring it).
ensure_cmake() {
    local venv="$PWD/target/cmake-venv"
    local version
    version="$(cmake --version 2>/dev/null | head -1 || true)"
    if ! awk -v line="$version" 'BEGIN { split(line, w, " "); split(w[3], v, "."); exit !(v[1] > 3 || (v[1] == 3 && v[2] >= 26)) }'; then
        if [ ! -x "$venv/bin/cmake" ]; then
            echo "dev.sh: installing cmake (>= 3.26) with pip into target/cmake-venv" >&2
            python3 -m venv "$venv"
            "$venv/bin/python" -m pip install -q --disable-pip-version-check "cmake>=3.26"
        fi
        export PATH="$venv/bin:$PATH"
    fi
    if ! command -v make >/dev/null 2>&1; then
        if [ ! -x "$venv/bin/ninja" ]; then
            echo "dev.sh: no make: installing ninja with pip into target/cmake-venv" >&2
            [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
            "$venv/bin/python" -m pip install -q --disable-pip-version-check ninja
        fi
        export PATH="$PATH:$venv/bin"
        export CMAKE_GENERATOR=Ninja
    fi
}

# The static binary: target/static/release/etde (its own target folder, so
# the dynamically linked build in target/ stays as it is).
static_build() {
    ensure_cmake
    cargo build --release --bin etde --features static-hdf5 --target-dir target/static
    echo "dev.sh: built target/static/release/etde (HDF5 inside)" >&2
}

# The portable wheel: HDF5 compiled into the extension, so auditwheel's
# check finds only the C library and its kin and tags it manylinux, with
# the oldest glibc the build machine's symbols allow (manylinux_2_35 on
# Debian 12; build inside a manylinux container for an older one).
wheel_build() {
    ensure_cmake
    local venv="target/wheel-venv"
    [ -x "$venv/bin/maturin" ] || { python3 -m venv "$venv" && "$venv/bin/python" -m pip install -q "maturin>=1.9,<2"; }
    rm -f target/wheels/etde-*.whl
    "$venv/bin/maturin" build --release --quiet --features static-hdf5 --target-dir target/static \
        --interpreter "$(command -v python3)" --auditwheel check -o target/wheels
    ls target/wheels/etde-*manylinux*.whl
}

# Checks of the static binary and the portable wheel (CI runs them).
portable_checks() {
    deps
    static_build
    wheel_build
    local bin=target/static/release/etde
    if ldd "$bin" | grep -i hdf5 >/dev/null; then
        echo "dev.sh: the static binary links a shared HDF5:" >&2; ldd "$bin" >&2; exit 1
    fi
    echo "dev.sh: ldd of the static binary:" >&2; ldd "$bin" >&2
    cargo build --release --bin etde
    ETDE_STATIC_BIN="$PWD/$bin" cargo test --release --test portable
    local tmp
    tmp="$(mktemp -d)"
    # shellcheck disable=SC2064 # the folder is known now
    trap "rm -rf '$tmp'" EXIT
    python3 -m venv "$tmp/venv"
    "$tmp/venv/bin/python" -m pip install -q --disable-pip-version-check numpy pytest h5py tqdm \
        target/wheels/etde-*manylinux*.whl
    local ext
    ext="$("$tmp/venv/bin/python" -c 'import etde._etde as m; print(m.__file__)')"
    if ldd "$ext" | grep -i hdf5 >/dev/null; then
        echo "dev.sh: the wheel's extension links a shared HDF5:" >&2; ldd "$ext" >&2; exit 1
    fi
    # The wheel's subset (its own checks, the job inputs and the run
    # control, against the static binary), with no library path.
    env -u LD_LIBRARY_PATH ETDE_PORTABLE=1 ETDE_BIN="$PWD/$bin" "$tmp/venv/bin/python" -m pytest -q \
        -p no:cacheprovider python/tests/test_portable.py python/tests/test_inputs.py python/tests/test_control.py
}

case "${1:-}" in
    deps) deps ;;
    cluster-deps) cluster_deps ;;
    run)
        shift
        deps
        cargo run --release --quiet --bin etde -- evolve "$@"
        ;;
    test)
        shift
        deps
        skips="$(mktemp)"
        ETDE_SKIP_LOG="$skips" cargo test --release --workspace "$@"
        report_skips "$skips"
        python_tests
        ;;
    python)
        deps
        python3 -m pip install .
        ;;
    static) static_build ;;
    wheel) wheel_build ;;
    portable) portable_checks ;;
    *)
        echo "usage: ./dev.sh run [job.toml] [-o out.h5] | ./dev.sh test | ./dev.sh python | ./dev.sh static | ./dev.sh wheel | ./dev.sh portable | ./dev.sh deps | ./dev.sh cluster-deps" >&2
        exit 2
        ;;
esac
