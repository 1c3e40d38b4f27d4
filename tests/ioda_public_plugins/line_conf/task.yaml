max_steps: 40    # step budget of one episode
gain_hint: 1.0   # unused: a float key, typed by its default
