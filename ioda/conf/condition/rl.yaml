# The policy sees the real state, unaltered.
name: rl
