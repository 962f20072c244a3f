"""Trains the pose transformer and writes its checkpoint.

    python -m launch.train_pose            # the shipped tdrl_suite/data/pose_prior.msgpack

Tuples come from ``--tuples`` (``module:function``, called with a split name); a seeded
``--val_fraction`` of the training tuples is held out for the stopping criterion.
"""

import dataclasses
import hashlib
import shlex
import sys

import jax
from absl import app, flags, logging

from tdrl_suite.models import prior, train_pose
from tdrl_suite.models.pose_transformer import YAW_ENCODINGS, PoseTransformer, PoseTransformerConfig

_TUPLES = flags.DEFINE_string(
    "tuples", "tdrl_suite.models.pose_dataset:load_tuples",
    "module:function returning (affordances, reference_poses, target_poses) for a split.")
_OUTPUT = flags.DEFINE_string("output", str(prior.SHIPPED_CHECKPOINT), "Checkpoint file to write.")
_SEED = flags.DEFINE_integer("seed", 0, "Seeds initialisation, minibatches and the validation split.")
_MAX_STEPS = flags.DEFINE_integer("max_steps", train_pose.TrainConfig.max_steps, "Step budget.")
_BATCH_SIZE = flags.DEFINE_integer("batch_size", train_pose.TrainConfig.batch_size, "Minibatch size.")
_VAL_FRACTION = flags.DEFINE_float("val_fraction", 0.05, "Training tuples held out for validation.")
_NUM_HEADS = flags.DEFINE_integer("num_heads", PoseTransformerConfig.num_heads, "Attention heads.")
_AFFORDANCE_NOISE = flags.DEFINE_list(
    "affordance_noise", [str(v) for v in train_pose.TrainConfig.affordance_noise],
    "Std of the noise added to training affordances: 6 values (m, m, m, rad, rad, rad).")
_RESIDUAL = flags.DEFINE_bool("residual", PoseTransformerConfig.residual,
                              "Read out a correction to the mean reference pose.")
_FF_DIM = flags.DEFINE_integer("ff_dim", PoseTransformerConfig.ff_dim, "Feed-forward width.")
_YAW_ENCODING = flags.DEFINE_enum(
    "yaw_encoding", PoseTransformerConfig.yaw_encoding, YAW_ENCODINGS,
    "How the network reads the affordances' yaw: periodic (cos 2 yaw, sin 2 yaw; a grasp's "
    "yaw is defined modulo pi) or linear.")


def main(argv):
    del argv
    tuples = train_pose.check_tuples(train_pose.load_tuple_source(_TUPLES.value)("train"))
    train_tuples, val_tuples = train_pose.split_validation(tuples, _VAL_FRACTION.value, _SEED.value)
    model_config = PoseTransformerConfig(num_heads=_NUM_HEADS.value, ff_dim=_FF_DIM.value,
                                         residual=_RESIDUAL.value,
                                         yaw_encoding=_YAW_ENCODING.value,
                                         num_affordances=tuples[0].shape[1],
                                         num_reference_poses=tuples[1].shape[1])
    train_config = train_pose.TrainConfig(
        batch_size=_BATCH_SIZE.value, max_steps=_MAX_STEPS.value, seed=_SEED.value,
        affordance_noise=tuple(float(v) for v in _AFFORDANCE_NOISE.value))
    logging.info("training on %d tuples, validating on %d, %s, %s",
                 len(train_tuples[0]), len(val_tuples[0]), model_config, train_config)
    result = train_pose.train(
        PoseTransformer(model_config), train_tuples, val_tuples, train_config,
        progress_fn=lambda h: logging.info(
            "epoch %(epoch)d step %(step)d train MSE %(train_loss).2e "
            "max val RMSE %(val_max_range_error).2f%% of range",
            dict(h, val_max_range_error=100 * h["val_max_range_error"])))
    metadata = {
        "command": shlex.join(["python", "-m", "launch.train_pose"] + sys.argv[1:]),
        "regenerate": prior.REGENERATE_COMMAND,
        "tuples": _TUPLES.value,
        # Identifies the training tuples, so a checkpoint older than its grasp library shows.
        "tuples_sha256": hashlib.sha256(b"".join(a.tobytes() for a in tuples)).hexdigest(),
        "num_train_tuples": len(train_tuples[0]),
        "num_val_tuples": len(val_tuples[0]),
        "train_config": dataclasses.asdict(train_config),
        "steps": result.steps,
        "epochs": result.epochs,
        "converged": result.converged,
        "seconds": round(result.seconds, 1),
        "val_max_range_error": float(result.val_range_error.max()),
        "jax_version": jax.__version__,
    }
    path = prior.save_checkpoint(_OUTPUT.value, model_config, result.variables, metadata)
    logging.info("%s after %d steps (%.0f s); max val error %.2f%% of range; wrote %s",
                 "converged" if result.converged else "step budget spent", result.steps,
                 result.seconds, 100 * result.val_range_error.max(), path)


if __name__ == "__main__":
    app.run(main)
