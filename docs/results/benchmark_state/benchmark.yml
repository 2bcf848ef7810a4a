algos:
- ppo
seeds: 3
timesteps: 2000000
eval_tasks: 16
liquid_model: flow
configs: configs/benchmark_state
command: pour-gym benchmark --algos ppo --seeds 3 --timesteps 2000000 --eval-tasks
  16 --configs configs/benchmark_state --workers 2 --out runs/benchmark_state
