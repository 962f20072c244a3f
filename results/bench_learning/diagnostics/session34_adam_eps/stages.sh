#!/bin/bash
# Trains cheetah-run seed 0 as bench.learning does, in stages, keeping a copy of each stage's newest checkpoint.
cd "$(git rev-parse --show-toplevel)"
W=runs/eps_probe/cheetah-run_0
mkdir -p runs/eps_probe
for N in 20000 150000 300000; do
  python -m launch.run --task=dmc:cheetah-run --agent=npg --env_steps=$N --horizon=1000 --num_episodes=2 --seed=0 --workdir=$W --video_every=0 --eval_every=15 --eval_episodes=10 >> $W.log 2>&1
  last=$(ls -d $W/checkpoints/* | sort -V | tail -1)
  cp -r $last runs/eps_probe/stage_$N
done
