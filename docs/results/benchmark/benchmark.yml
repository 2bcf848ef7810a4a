algos:
- ppo
- sac
- td3
- tqc
- recurrent_ppo
seeds: 3
timesteps: 30000
eval_tasks: 16
liquid_model: flow
configs: configs/benchmark
command: pour-gym benchmark --seeds 3 --timesteps 30000 --eval-tasks 16 --workers
  2 --out runs/benchmark
