"""First-order baselines for the ablation the paper claims but does not show.

Sugita, Tani & Butz (2011) argue (section "Discussion") that a first-order network with
parametric biases, and Tani's recurrent RNNPB (Tani 2003; Tani, Ito & Sugita 2004), could not
learn the compositional structure the sNNPB learns. They give no numbers. This package builds two
such networks so the claim can be tested on the same data, learning rule, recognition and
imitation test as the sNNPB:

    nnpb    [1, VI(t), PB] --tanh--> H --tanh--> VR --linear--> MO(t)
            PB is an extra *input* of the sem-net (PB -> H). The readout w_MO<-VR is an ordinary
            weight matrix, the same for every concept: it does not depend on PB (first order).
    rnnpb   [1, VI(t), PB, C(t)] --tanh--> H(t) --tanh--> VR --linear--> MO(t),  C(t) = H(t-1)
            an Elman network (context layer C = copy of the previous hidden state, zero at t = 0)
            with PB as extra input: the RNNPB family, trained by backpropagation through time.

Sizes are the sNNPB's where they apply (H 20, VR 12, PB 6; VI and MO from the setup), initial
weights uniform in [-0.1, 0.1], every u_i starts at zero. What is ours, not Tani's: the RNNPB
here predicts only the motor command MO(t) from the retina (Tani's RNNPB also predicts the next
sensory state), its context is the Elman copy of H, and both are trained with the paper's
Algorithm 1 (Eq. 13-16, full batch, error averaged over samples) instead of their original
schedules. Recognition fits u with W frozen by the sNNPB's recognition loop (the momentum rule,
Eq. 13-14, `recognition.momentum_descent`); the error is not quadratic in u here, so there is no
exact optimum to compare with.

    networks.py      BaselineConfig, FirstOrderPB (both kinds), the autograd reference of E
    engines.py       fast exact gradients: the NNPB on the blocked engine, the RNNPB by numpy BPTT
    training.py      Algorithm 1 for a baseline, the shipped iteration counts and alphas
    recognition.py   recognition with W frozen, the shipped recognition iterations
"""

from ..setups import BASELINE_MODELS, MODELS, check_model
from .engines import FirstOrderBlocked, RecurrentEngine
from .networks import (
    BASELINE_WEIGHT_NAMES,
    BaselineConfig,
    BaselinePolicy,
    FirstOrderPB,
    Prepared,
    baseline_error,
    baseline_error_and_gradients,
)
from .recognition import BASELINE_RECOGNITION_ITERATIONS, baseline_recognition_config, recognise_baseline
from .training import BASELINE_ALPHA, BASELINE_ITERATIONS, baseline_train_config, train_baseline

__all__ = [
    "BASELINE_ALPHA",
    "BASELINE_ITERATIONS",
    "BASELINE_MODELS",
    "BASELINE_RECOGNITION_ITERATIONS",
    "BASELINE_WEIGHT_NAMES",
    "MODELS",
    "BaselineConfig",
    "BaselinePolicy",
    "FirstOrderBlocked",
    "FirstOrderPB",
    "Prepared",
    "RecurrentEngine",
    "baseline_error",
    "baseline_error_and_gradients",
    "baseline_recognition_config",
    "baseline_train_config",
    "check_model",
    "recognise_baseline",
    "train_baseline",
]
