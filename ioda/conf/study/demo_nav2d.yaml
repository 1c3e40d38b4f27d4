# @package _global_
# A small two-condition protocol on nav2d (a quick pilot, and the tests' protocol): a short
# practice, one watched rollout, then RL and IODA in counterbalanced order (a 2x2 Latin
# square: even participants RL first, odd ones IODA first), two 7-point questions after each.
#   ioda-play +study=demo_nav2d participant=0
defaults:
  - override /task: nav2d

window:
  overlay: participant

study:
  name: demo_nav2d
  dir: studies/${study.name}
  task: nav2d
  conditions: [rl, ioda]
  order: latin_square
  practice:
    seconds: 20
    axes: all                  # drive x and y yourself
    task: {}
  familiarization:
    episodes: [0]              # one rollout of D
    history: task
  questions:
    scale: 7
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
    practice: >-
      Practice: you drive x (left/right) and y (down/up) yourself. Press Return when ready.
    familiarization: Watch the robot drive to its goal on its own. Nothing to press.

hydra:
  run:
    dir: ${study.dir}/participant_${participant}
