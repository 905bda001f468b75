"""The names the kit's configurations choose from: the three setups, the three models and the
two training engines (and "auto", the command line's choice between them).

Torch-free, so the command line (`python -m snnpb ...`) can offer and check them without
loading torch.

Setups (paper, "Second-Order NN with Parametric Biases"): 'hue-linear' (VI 27, MO 2),
'rgb-linear' (VI 36, MO 2) and 'hue-gaussian' (VI 27, MO 10: each wheel speed coded by five
normal densities, `model.gaussian_code`). Models: the paper's sNNPB and the two first-order
baselines of the ablation (`snnpb.baselines`).
"""

from __future__ import annotations

SETUPS = {  # setup name -> (visual code, N_VI, motor code, N_MO)
    "hue-linear": ("hue", 27, "linear", 2),
    "rgb-linear": ("rgb", 36, "linear", 2),
    "hue-gaussian": ("hue", 27, "gaussian", 10),
}
VALID_SETUPS = tuple(SETUPS)

BASELINE_MODELS = ("nnpb", "rnnpb")  # first order, feed-forward; Elman recurrent (snnpb.baselines)
MODELS = ("snnpb",) + BASELINE_MODELS  # every model `--model` accepts
ENGINES = ("blocked", "fused")  # the sNNPB's training engines (learning.TrainConfig also takes the autograd reference)
AUTO_ENGINE = (
    "auto"  # `--engine`'s default: fused where this machine can build it, else blocked (engines.resolve_engine)
)
ENGINE_CHOICES = (AUTO_ENGINE,) + ENGINES  # what `--engine` accepts


def check_setup(setup: str) -> str:
    if setup not in SETUPS:
        raise ValueError(f"unknown setup {setup!r}; valid setups: {', '.join(VALID_SETUPS)}")
    return setup


def check_model(model: str) -> str:
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; valid models: {', '.join(MODELS)}")
    return model
