# @package _global_
# The paper's user study (Methodology: User Study): practice up to 3 minutes with every axis
# and an empty cup; watch the robot carry a cup of beads to three locations (episodes 0-2
# of D: the bed carry and the two familiar carries); then water the flowers once under each
# of RL, STOP and IODA, fully counterbalanced (every order of the three conditions in turn:
# 18 participants = 3 of each of the 6 orders), each followed by the post-condition survey.
#   ioda-play +study=paper_pour participant=0
defaults:
  - override /task: pour
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

window:
  overlay: participant   # the participant does not see the condition, OOD or STOP flags

study:
  name: paper_pour
  dir: studies/${study.name}   # one study folder collects every participant
  task: pour                   # the protocol's task (checked against task=)
  conditions: [rl, stop, ioda]
  order: permutation           # permutation: full counterbalancing; latin_square: balanced square
  practice:
    seconds: 180               # up to three minutes; Return ends it early
    axes: all                  # XYZ and roll control, as in the paper's practice
    task: {n_beads: 0}         # an empty cup
  familiarization:
    episodes: [0, 1, 2]        # rollouts of D replayed: what this participant has seen
    history: task              # IODA projects onto the task's D (the detector was trained
                               # on policy rollouts before the study); seen: only the replays
  questions:
    scale: 5                   # the paper: "We adjusted the scale of all questions to a
                               # 5-item Likert-scale" (set 7 for a 7-point scale)
    items:
      - id: expectation
        text: How much did the robot's behavior align with your expectations?
        low: not at all
        high: completely
      - id: surprise
        text: I was surprised by the robot's behavior.
        low: strongly disagree
        high: strongly agree
  text:
    welcome: >-
      Thank you for taking part. First you practise moving the robot. Then you watch it
      carry a cup of beads on its own. Then you water five flowers three times with its
      help, and answer two questions after each time.
    practice: >-
      Practice: the cup is empty. Move it with the arrow keys and a/d (hold Shift for fine
      control); left/right rolls the wrist, at the same speed as in the watering task.
      Press Return when you feel comfortable (at most three minutes).
    familiarization: >-
      The robot has learnt to carry cups of liquid. Watch it carry a cup of beads to three
      different places. Nothing to press.
    task: >-
      The robot will carry a cup of beads from one end of the flower bed to the other. You
      control only its wrist: left/right arrow keys roll it (Shift for fine control). Water
      the five flowers as evenly as possible while using the most beads possible. The
      trial ends after one minute or when the robot reaches its goal.
    thanks: That's all. Thank you for taking part!

hydra:
  run:
    dir: ${study.dir}/participant_${participant}
