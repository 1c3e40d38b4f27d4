# The policy sees the state IODA imagines (Algorithm 1).
name: ioda
