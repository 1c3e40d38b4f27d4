# The paper's 2D navigation example (Fig. 2), at a severity level (ioda.tasks.nav2d.levels).
variant: leave_penalty    # leave_penalty (Fig. 2b) or return (Fig. 2c)
level: near               # near, mid, sparse, far, unseen_goals (ioda.tasks.nav2d.levels)
policy_seed: 0            # which shipped policy (training seed 0-4); its own rollouts are D
max_steps: 400            # step budget of one episode
n_subgoals: null          # subgoals outside the workspace before the goal (null = the level's)
subgoal_margin: null      # [low, high] distance of a subgoal beyond the workspace edge (null = the level's)
history_rollouts: null    # use only the first N rollouts of the history (null = the level's; all for most)
history_goal_band: null   # keep only rollouts whose goal has |y| <= this (null = the level's; all for most)
behaviour_tolerance: 0.25 # oracle_behaviour: y commands at s and at its nearest state of D differ by more
wrong_tolerance: 0.5      # oracle_wrong: the y command is more than this from the time-optimal one toward the goal
policy: null              # SAC zip; null = the shipped policy of the variant and policy_seed
history: null             # History .npz; null = the shipped rollouts of that policy
