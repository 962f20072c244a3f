"""What the launch commands print: the run's own lines, and real warnings.

By default absl's INFO records (JAX's accelerator probe on a CPU machine, Ray's start-up)
are hidden, and so is the RuntimeWarning that JAX raises when Ray or a subprocess forks
(the child execs a new program at once, so the deadlock it warns of cannot happen);
``--verbosity=0`` (or higher) brings both back.
"""

import warnings

from absl import flags, logging


def quiet_unless_verbose():
    """Call first thing in ``main``: hides the plumbing unless ``--verbosity`` was given."""
    if flags.FLAGS["verbosity"].present:
        return
    logging.set_verbosity(logging.WARNING)
    warnings.filterwarnings("ignore", message=r"os\.fork\(\) was called", category=RuntimeWarning)
