# gymnasium's Reacher-v5: the user turns the shoulder, the SAC policy works the elbow.
max_steps: 50             # steps of one episode (Reacher's horizon)
success_radius: 0.02      # m: a final fingertip-to-target distance within this is a success
stop_distance: 0.05       # stop: fails while farther than this from the target (m) ...
stop_speed: 0.05          # ... and the distance grows faster than this (m/s)
policy: null              # SAC zip; null = the shipped policy (policies/sac.zip)
history: null             # History .npz; null = the shipped rollouts (histories/watched.npz)
history_rollouts: null    # use only the first N rollouts of the history (null = all)
