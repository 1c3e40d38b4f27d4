# Partitioned LunarLander: the user's pilot picks where to land (side engines), the policy
# lands softly (main engine), at a severity level (ioda.tasks.lander.levels).
level: pad                # pad, near, far, sparse (ioda.tasks.lander.levels)
policy_seed: 0            # which shipped policy (training seed 0-4); its own rollouts are D
max_steps: 600            # step budget of one episode (50 steps a simulated second)
target_range: null        # [low, high] distance of the target from the pad's centre (null = the level's)
history_rollouts: null    # use only the first N rollouts of the history (null = the level's; all for most)
radius: 0.15              # a landing within this of the target (observation x) succeeds
behaviour_tolerance: 0.25 # oracle_behaviour: main-engine throttle at s and at its nearest state of D differ by more
policy: null              # actor .npz; null = the shipped policy of policy_seed
history: null             # History .npz; null = the shipped rollouts of that policy
