import sys, tempfile, time
from pathlib import Path
sys.path.insert(0, "benchmarks")
from bench_sweep import _spec
from sitstand.batch.run import run_sweep
import pyarrow.parquet as pq

if __name__ == "__main__":
    out = []
    for scenario, starts, cases in (("aided-spring", 1, 30), ("aided-spring", 1, 100), ("unaided", 8, 200), ("aided-spring", 8, 30)):
        spec = _spec(scenario, cases, starts, True)
        with tempfile.TemporaryDirectory() as tmp:
            r = run_sweep(spec, Path(tmp) / "o", workers=2, progress=False)
            t = pq.read_table(Path(tmp) / "o" / "results.parquet").to_pydict()
        fb = sum(m not in ("sqp", None) and w != "" for m, w in zip(t["solver.method"], t["solver.warm_from"]))
        out.append(f"{scenario} {starts}st {cases}: wall {r.elapsed_s:.2f} s ({cases/r.elapsed_s:.1f}/s) compute {r.compute_s:.2f} s ({cases/r.compute_s:.1f}/s); warm-started {sum(w != '' for w in t['solver.warm_from'])}, not by SQP {fb}, statuses {sorted(set(t['status']))}")
    print("\n".join(out))
