# ioda-play: a person drives the user's axes live in a window; the policy drives the rest
# under the condition. Same groups as ioda-bench (task, condition, detector, metric, search)
# plus the input device and the task's view; +study=<protocol> runs one study participant.
defaults:
  - task: nav2d
  - condition: ioda
  - detector: deep_svdd
  - metric: l1
  - search: kdtree
  - device: keyboard
  - optional view: ${task}   # the task's view (ioda/conf/view/<task>.yaml); none: env.render() only
  - _self_

seed: 0              # episode i is the task's trial (seed, i), the one ioda-bench runs
episodes: 1          # free play: episodes to drive, each recorded
participant: anon    # who drives: results get user=human:<participant>; study mode: an integer
cache_dir: .ioda_cache   # fitted detectors/metrics/indexes, shared with ioda-bench; null disables
append_history: null     # a History .npz each recorded episode is appended to (created if missing)
grow: false              # each episode the person drives joins D for the next (under ioda)

window:
  size: [960, 600]   # pixels; the scene on the left, a panel of `panel` pixels on the right
  panel: 300
  font_size: 20
  rate_hz: null      # control steps per second; null = the env's own (metadata render_fps: 20 Hz
                     # for nav2d and for pour, whose step is 0.05 s of simulated time)
  realtime: true     # false: no waiting, steps as fast as they compute (replays and tests)
  scene_every: 1     # without realtime: redraw the scene every N steps
  max_skip: 10       # with realtime: a scene that would make the next tick late is skipped, at
                     # most N steps in a row (the panel is redrawn every step)
  overlay: full      # full: condition, OOD and STOP shown; participant: hidden (study mode)
  video: true        # record each episode as video_<episode>.gif
  video_fps: 10
  video_scale: 0.5
  end_pause_s: 1.0   # the last frame stays up this long after an episode (real time only)

hydra:
  help:
    app_name: ioda-play
    header: |
      ioda-play: drive the user's axes yourself (keyboard, gamepad or a replayed key log)
      while the policy drives the rest under rl, stop or ioda; or run one participant of a
      user study through its protocol (+study=...).
    template: |
      ${hydra.help.header}
      Usage: ioda-play [group=option ...] [key=value ...]
        ioda-play task=nav2d condition=ioda participant=alice episodes=3
        ioda-play task=pour condition=stop device=gamepad device.dead_zone=0.2
        ioda-play +study=paper_pour participant=4     (one participant; see docs/study.md)

      == Keys ==
        arrow keys       the user's axes (left/right: the first, down/up: the second);
                         hold left shift for fine control (device.slow of full speed)
        space            pause / go on        r   restart the episode
        return           continue (ends practice early)   escape   quit
      == The app's own options ==
        episodes=N, seed=N, participant=ID, append_history=PATH, grow=true, window.*, device.*
        outputs: a job folder like ioda-bench's (results.csv with user=human:<participant>,
        trajectories.npz, summary.json last), plus video_<i>.gif, keys_<i>.json (a key log
        that device=scripted replays) and timing_<i>.json

      == Config groups (group=option) ==
      ${ioda_groups:}

      == This run's config (--cfg job prints it resolved) ==
      $CONFIG
      ${hydra.help.footer}
  job:
    chdir: false
  run:
    dir: outputs/play/${task.name}/${now:%Y-%m-%d_%H-%M-%S}
