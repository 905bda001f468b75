"""Time one network's full evaluation, for each setup: recognition of the 36 interactions (book/choices.md, Recognition)
and the imitation test, 36 x 280 closed-loop episodes of 250 steps (book/choices.md, Imitation test).

    python benchmarks/bench_eval.py [--setup hue-linear ...] [--checkpoint PATH] [--jobs 2] [--repeat 3] [--json OUT]

Without --setup it times all three setups, one after the other, and prints a line per setup.
Without a checkpoint it times the shipped Block 4 seed 0 network of each setup (snnpb/pretrained),
the evaluation the reproduction runs. --fresh times freshly initialised networks instead: their
episodes cost more (an untrained hue-gaussian network drives its wheels to full speed, into walls
and cylinders, so the physics has more contacts to resolve), a figure for the untrained rows.
Target: <= 10 s on 2 cores for every setup, and hue-gaussian within 1.15 x hue-linear (the ratio is
printed when both run). --decoder auto numpy times the hue-gaussian evaluation a second time with
the Gaussian decoder's numpy search ($SNNPB_DECODER=numpy), the baseline of its compiled search
(decode_search.c), in the same run. As on an AVX2 machine:

    ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2 python benchmarks/bench_eval.py --repeat 3 \
        --setup hue-linear hue-gaussian --decoder auto numpy
"""

import argparse
import json
import os
import time

from standin import describe_limits

from snnpb.checkpoint import load_checkpoint
from snnpb.imitation import ImitationConfig, imitation_test, network_policy_for
from snnpb.model import SNNPB, VALID_SETUPS, ModelConfig
from snnpb.recognition import recognise, recognition_dataset
from snnpb.reproduction import PRETRAINED


def time_evaluation(net, scenes: int, jobs: int) -> dict:
    t0 = time.perf_counter()
    examples = recognition_dataset(seed=0, jobs=jobs)  # 36 x 12 fresh teacher sequences
    rec = recognise(net, examples)
    t1 = time.perf_counter()
    table = imitation_test(
        network_policy_for(net, rec.concept_vectors), ImitationConfig(scenes=scenes), seed=0, jobs=jobs
    )
    t2 = time.perf_counter()
    return {
        "setup": net.config.setup,
        "seconds": t2 - t0,
        "recognition_seconds": t1 - t0,
        "imitation_seconds": t2 - t1,
        "recognition_steps": len(examples),
        "mean_success": float(table.success.mean()),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--checkpoint", nargs="+", help="networks to time (default: the shipped Block 4 seed 0 network of each setup)"
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="freshly initialised networks instead (an untrained network drives differently)",
    )
    p.add_argument("--setup", nargs="+", choices=VALID_SETUPS, help="default: all three (or the checkpoint's)")
    p.add_argument("--scenes", type=int, default=280)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="evaluations per setup, interleaved; the median is reported (a VM's timings scatter by 10%%)",
    )
    p.add_argument(
        "--decoder",
        nargs="+",
        choices=("auto", "numpy"),
        default=["auto"],
        help="the Gaussian decoder's search for hue-gaussian: auto (compiled where a C compiler is found) "
        "and/or numpy (the baseline)",
    )
    p.add_argument("--json")
    a = p.parse_args()
    setups = a.setup or VALID_SETUPS
    if a.fresh:
        nets = [SNNPB(ModelConfig(s), seed=0) for s in setups]
    else:
        paths = a.checkpoint or [PRETRAINED / f"block4-{s}-seed0.pt" for s in setups]
        nets = [load_checkpoint(path)[0] for path in paths]
    steps = 36 * a.scenes * ImitationConfig().steps
    print(
        f"{a.jobs} processes, {steps / 1e6:.2f} M robot-steps per imitation test; load average {os.getloadavg()[0]:.2f}"
    )
    print(f"{'setup':22s}{'recognition':>13s}{'imitation':>11s}{'full':>9s}   (target <= 10 s on 2 cores)")
    cases = [(net, d) for net in nets for d in (a.decoder if net.config.setup == "hue-gaussian" else ["auto"])]
    runs = {case: [] for case in range(len(cases))}
    for _ in range(max(1, a.repeat)):  # interleaved, so a busy spell hurts every setup alike
        for case, (net, decoder) in enumerate(cases):
            os.environ["SNNPB_DECODER"] = decoder  # inherited by the forked workers
            runs[case].append(dict(time_evaluation(net, a.scenes, a.jobs), decoder=decoder))
    os.environ.pop("SNNPB_DECODER")
    results, seconds = [], {}
    for case, (_, decoder) in enumerate(cases):
        rs = sorted(runs[case], key=lambda r: r["seconds"])
        r = dict(rs[len(rs) // 2], repeats=[round(x["seconds"], 3) for x in runs[case]])  # the median run
        results.append(r)
        name = r["setup"] + ("" if decoder == "auto" else f" ({decoder})")
        seconds[name] = r["seconds"]
        spread = f"   (of {len(rs)}: {rs[0]['seconds']:.2f}-{rs[-1]['seconds']:.2f} s)" if len(rs) > 1 else ""
        print(
            f"{name:22s}{r['recognition_seconds']:11.2f} s{r['imitation_seconds']:9.2f} s{r['seconds']:7.2f} s"
            f"   mean success {100 * r['mean_success']:.1f}% (a sanity figure){spread}",
            flush=True,
        )
    if "hue-gaussian" in seconds and "hue-linear" in seconds:  # the Gaussian decoding's cost, in the same run
        print(f"hue-gaussian / hue-linear = {seconds['hue-gaussian'] / seconds['hue-linear']:.3f}   (target <= 1.15)")
    if "hue-gaussian (numpy)" in seconds and "hue-linear" in seconds:
        numpy_ratio = seconds["hue-gaussian (numpy)"] / seconds["hue-linear"]
        print(f"hue-gaussian (numpy decoder) / hue-linear = {numpy_ratio:.3f}   (the baseline)")
    print(f"load average at end {os.getloadavg()[0]:.2f}{describe_limits()}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"jobs": a.jobs, "scenes": a.scenes, "setups": results, "seconds": seconds}, f, indent=1)


if __name__ == "__main__":
    main()
