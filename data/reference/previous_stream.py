"""Regenerate previous_stream.toml: the Monte Carlo statistics of every
data/ example that simulates, from etde built at commit 6866438 (the
engine before the batched sampler: one xoshiro256++ stream per
replication, rand_distr's ziggurat one normal at a time, one uniform for
the delivered count and one per delivered node).

usage: python previous_stream.py OLD_ETDE_BINARY > previous_stream.toml
(needs h5py; run from the repository root)."""
import os, subprocess, sys, tempfile, tomllib
import h5py

binary = sys.argv[1]
jobs = [(n, open(f"data/{n}.toml").read()) for n in
        ["simulate_example", "simulate_network_size", "threshold_coupled", "design_example"]]
for net in tomllib.load(open("data/validation/coupled_networks.toml", "rb"))["network"]:
    # The short runs of tests/coupled.rs.
    jobs.append((f"validation/{net['name']}", net["job"].replace("periods = 100000", "periods = 25000")))

def moments(g):
    out = {}
    for key in ["state_second_moment", "estimation_error_second_moment", "prediction_error_second_moment"]:
        out[key] = [float(g[key][()]), float(g[key + "_se"][()]), bool(g[key + "_settled"][0])]
    count = g["count"][:]
    out["p_event"] = [[float(v), float(s), int(c)] for v, s, c in
                      zip(g["p_event"][:4], g["p_event_se"][:4], count[:4])]
    out["delivery_by_run"] = [[float(v), float(s), int(c)] for v, s, c in
                              zip(g["delivery_by_run"][:4], g["delivery_by_run_se"][:4], g["events_by_run"][:4])]
    return out

print("# Monte Carlo statistics of every data/ example that simulates, from the")
print("# previous random stream (etde at commit 6866438; see previous_stream.py,")
print("# which wrote this file). tests/stream.rs checks that today's stream")
print("# gives the same statistics within their standard errors.")
with tempfile.TemporaryDirectory() as d:
    for name, text in jobs:
        path = os.path.join(d, "job.toml")
        open(path, "w").write(text)
        out = os.path.join(d, "out.h5")
        rc = subprocess.run([binary, "simulate", path, "-o", out, "-q", "--threads", "2"],
                            capture_output=True).returncode
        print(f"\n[[example]]\nname = \"{name}\"")
        if rc != 0:
            print("diverges = true")
            continue
        with h5py.File(out) as h:
            rel, rel_se = h["simulation/reliability"][:], h["simulation/reliability_se"][:]
            print(f"reliability = {[[float(a), float(b)] for a, b in zip(rel, rel_se)]}")
            groups = sorted(k for k in h.keys() if k.startswith("loop_"))
            groups = [h[f"{k}/simulation"] for k in groups] or [h["simulation"]]
            for g in groups:
                m = moments(g)
                print("[[example.loop]]")
                for key, v in m.items():
                    print(f"{key} = {str(v).replace('True', 'true').replace('False', 'false')}")
        os.remove(out)
