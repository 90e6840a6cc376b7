import sys, tempfile, time
from pathlib import Path
sys.path.insert(0, "benchmarks")
import sitstand.batch.run as R
from bench_sweep import _spec

T = {}
def wrap(name, f):
    def g(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            T[name] = T.get(name, 0) + time.perf_counter() - t
    return g
for n in ("expand", "representatives", "warm_cases", "results_table", "write_table", "_dispatch"):
    setattr(R, n, wrap(n, getattr(R, n)))
import contextlib
orig = R._client
@contextlib.contextmanager
def client(*a):
    t = time.perf_counter()
    with orig(*a) as c:
        T["cluster up"] = time.perf_counter() - t
        yield c
        t2 = time.perf_counter()
    T["cluster down"] = time.perf_counter() - t2
R._client = client
if __name__ == "__main__":
    spec = _spec("aided-spring", 30, 1, True)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        r = R.run_sweep(spec, Path(tmp) / "o", workers=2, progress=False)
        print("total", time.perf_counter() - t, {k: round(v, 3) for k, v in T.items()})
