# The paper's 2D navigation example (Fig. 2).
variant: leave_penalty    # leave_penalty (Fig. 2b) or return (Fig. 2c)
max_steps: 400            # step budget of one episode
n_subgoals: 2             # subgoals outside the workspace, visited before the goal
policy: null              # SAC zip; null = the shipped policy of the variant
history: null             # History .npz; null = the shipped 1000 rollouts of the variant
history_rollouts: null    # use only the first N rollouts of the history (null = all)
