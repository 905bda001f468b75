"""Time one network's full evaluation: recognition of the 36 interactions (SPEC 9) and the
imitation test, 36 x 280 closed-loop episodes of 250 steps (SPEC 10).

    python benchmarks/bench_eval.py [--checkpoint PATH] [--setup hue-linear] [--jobs 2] [--json OUT]

Without a checkpoint it uses a freshly initialised network of the setup: evaluation costs the
same for any weights (the network runs every step of every episode either way).
Target: <= 15 s on 2 cores.
"""

import argparse
import json
import time

from snnpb.checkpoint import load_checkpoint
from snnpb.imitation import ImitationConfig, imitation_test, network_policy_for
from snnpb.model import SNNPB, ModelConfig
from snnpb.recognition import recognise, recognition_dataset


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint")
    p.add_argument("--setup", default="hue-linear")
    p.add_argument("--scenes", type=int, default=280)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--json")
    a = p.parse_args()
    net = load_checkpoint(a.checkpoint)[0] if a.checkpoint else SNNPB(ModelConfig(a.setup), seed=0)

    t0 = time.perf_counter()
    examples = recognition_dataset(seed=0, jobs=a.jobs)  # 36 x 12 fresh teacher sequences
    rec = recognise(net, examples)
    t1 = time.perf_counter()
    table = imitation_test(network_policy_for(net, rec.concept_vectors), ImitationConfig(scenes=a.scenes), seed=0, jobs=a.jobs)
    t2 = time.perf_counter()

    steps = 36 * a.scenes * ImitationConfig().steps
    print(f"setup {net.config.setup}, {a.jobs} processes")
    print(f"recognition (36 x 12 examples, {len(examples)} steps): {t1 - t0:6.2f} s")
    print(f"imitation ({steps / 1e6:.2f} M robot-steps):          {t2 - t1:6.2f} s")
    print(f"full evaluation:                            {t2 - t0:6.2f} s   (target <= 15 s on 2 cores)")
    print(f"mean success {100 * table.success.mean():.1f}% (a sanity figure, not a benchmark)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"seconds": t2 - t0, "recognition_seconds": t1 - t0, "imitation_seconds": t2 - t1, "setup": net.config.setup, "jobs": a.jobs}, f, indent=1)


if __name__ == "__main__":
    main()
