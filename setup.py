"""tdrl_suite: transformer-guided dexterous relocation with the ADROIT hand."""

import setuptools

setuptools.setup(
    name="tdrl_suite",
    version="0.1.0",
    description=(
        "T-DRL re-implementation: dm_control Relocate tasks for the ADROIT hand, "
        "depth perception, a Flax pose transformer and JAX NPG agents."
    ),
    python_requires=">=3.11,<3.13",
    packages=setuptools.find_packages(include=["tdrl_suite*", "launch*", "bench*"]),
    package_data={"tdrl_suite": ["data/*.npz", "data/*.msgpack", "data/*.json",
                               "data/policies/*/*.msgpack", "data/policies/*/*.json",
                               "data/policies/*/*.npz"]},
    install_requires=[
        # dm_control pins its MuJoCo; 1.0.52 is the first release that works with
        # mujoco 4.0.1 (1.0.50 breaks against mujoco 4.0.0).
        "dm-control>=1.0.52,<1.1",
        "mujoco>=4.0.1,<4.1",
        "dm-env>=1.6",
        # On Python 3.11 jax resolves to 0.10.x (>= 0.11 needs Python >= 3.12).
        "jax>=0.10,<0.13",
        "flax>=0.12.8,<0.13",
        "optax>=0.2.8",
        "numpy>=1.26",
        "scipy>=1.11",
        "absl-py>=2.0",
        # Only as the source of the ADROIT model files (MIT / Apache-2.0).
        "gymnasium-robotics==1.4.2",
        "gymnasium>=1.0",
        "ray>=2.40",
        "imageio>=2.30",
        # imageio's MP4 plugin: it ships its own ffmpeg binary (none is installed here).
        "imageio-ffmpeg>=0.5",
        "matplotlib>=3.8",
        "tensorboardX>=2.6",
    ],
    extras_require={
        "dev": ["pytest>=8", "pytest-timeout>=2.2", "pytest-xdist>=3.5"],
        # Only for the slow test that trains a PyTorch agent on the Gymnasium adapter.
        "torch": ["stable-baselines3>=2.3"],
    },
)
