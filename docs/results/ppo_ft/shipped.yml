source: runs/v1/ppo_ft/seed0/checkpoints/model_420000.zip
zip: agents/ppo/Pour-v1.zip
sha1: a3ce074a45594e705cbb902d7903e739115e9940
n_updates: 250
num_timesteps: 420000
command: python -m agents.export runs/v1/ppo_ft/seed0/checkpoints/model_420000.zip
  agents/ppo/Pour-v1 --record docs/results/ppo_ft/shipped.yml
