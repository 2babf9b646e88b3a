#!/usr/bin/env python3
"""onnxruntime side of the tract parity benchmark (driven by `cargo run -p vitastar-bench --bin tract_parity`).

Reads <dir>/inputs.json, a list of {"name", "shape", "file"} with raw little-endian f32 input
tensors written by the Rust side, runs the ONNX model on each with onnxruntime's CPU provider,
writes the raw f32 outputs to <dir>/ort_<name>.f32 and prints one JSON object to stdout:
{"onnxruntime": version, "threads": T, "results": {name: {"ms": [...], "load_ms": x}}}.

Needs numpy and onnxruntime (scripts/install-bench.sh installs them).
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="ONNX model file")
    ap.add_argument("--dir", required=True, help="folder with inputs.json and the input tensors")
    ap.add_argument("--threads", type=int, default=1, help="intra-op threads (default 1)")
    ap.add_argument("--repeats", type=int, default=10, help="timed runs per input (default 10)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed runs per input first (default 2)")
    a = ap.parse_args()

    so = ort.SessionOptions()
    so.intra_op_num_threads = a.threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    t0 = time.perf_counter()
    sess = ort.InferenceSession(a.model, sess_options=so, providers=["CPUExecutionProvider"])
    load_ms = (time.perf_counter() - t0) * 1e3
    inp = sess.get_inputs()[0].name

    with open(os.path.join(a.dir, "inputs.json")) as f:
        inputs = json.load(f)
    results = {}
    for item in inputs:
        x = np.fromfile(os.path.join(a.dir, item["file"]), dtype="<f4").reshape(item["shape"])
        for _ in range(a.warmup):
            sess.run(None, {inp: x})
        times = []
        y = None
        for _ in range(a.repeats):
            t = time.perf_counter()
            y = sess.run(None, {inp: x})[0]
            times.append((time.perf_counter() - t) * 1e3)
        np.ascontiguousarray(y, dtype="<f4").tofile(os.path.join(a.dir, f"ort_{item['name']}.f32"))
        results[item["name"]] = {"ms": times, "shape": list(y.shape)}
    report = {"onnxruntime": ort.__version__, "threads": a.threads, "load_ms": load_ms, "results": results}
    json.dump(report, sys.stdout)
    print()


if __name__ == "__main__":
    main()
