"""Usage: python adam_eps.py CHECKPOINT/learner.msgpack...

Reads the value optimiser's Adam state from NPG checkpoints and reports how much sb3's
eps (1e-5) instead of optax's default (1e-8) would change each parameter's Adam step."""
import sys
import flax.serialization
import jax
import numpy as np

B2 = 0.999
for path in sys.argv[1:]:
    with open(path, "rb") as f:
        raw = flax.serialization.msgpack_restore(f.read())
    opt = raw["state"]["value_opt_state"]
    adam = opt["0"] if "0" in opt else opt
    count = int(np.asarray(adam["count"]))
    nu = np.concatenate([np.ravel(x) for x in jax.tree.leaves(adam["nu"])])
    nu = nu[nu > 0]  # return_scale: unused when value targets are not rescaled, never moves.
    root = np.sqrt(nu / (1 - B2**count))
    factor = (root + 1e-8) / (root + 1e-5)  # step with eps 1e-5 relative to eps 1e-8
    print(f"{path}: Adam count {count}, {root.size} parameters; sqrt(nu_hat) min {root.min():.3g}, "
          f"1st pct {np.percentile(root, 1):.3g}, median {np.median(root):.3g}; "
          f"step factor min {factor.min():.5f}, 1st pct {np.percentile(factor, 1):.5f}, "
          f"median {np.median(factor):.6f}; parameters changed by >1%: {(factor < 0.99).mean():.4f}")
