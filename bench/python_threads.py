"""Four fits with threads=1 in a ThreadPoolExecutor(2) against the same four in a row: the GIL is
released during a fit, so on 2 cores the pool takes about half the time. Prints both wall times.
Run: PYTHONPATH=build/python /usr/bin/python3 bench/python_threads.py [FACE_DIR]"""
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import maskle

case = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "examples" / "mh_neutral"
face, markers = str(case / "face.glb"), str(case / "markers.json")


def one(_):
    return maskle.fit(face, markers=markers, threads=1).weights.shape


one(0)  # warm up: page cache, Maskle file
t = time.perf_counter()
for i in range(4):
    one(i)
serial = time.perf_counter() - t
t = time.perf_counter()
with ThreadPoolExecutor(2) as pool:
    list(pool.map(one, range(4)))
pooled = time.perf_counter() - t
print(f"{case.name}: 4 fits threads=1 in a row: {serial:.2f} s; in ThreadPoolExecutor(2): {pooled:.2f} s "
      f"({serial / pooled:.2f}x)")
