tree: tiny
doc: >
  A fast tree for the eval/sweep tests (about a second a trial): look, pick the nearest block in the
  positive half-plane and place it by size. The score and robot seconds depend on the seed; `speed` and
  `strategy` are there for sweeps.
params:
  strategy: seed
  speed: {default: 1.0, type: float, min: 0.05, max: 1.0, doc: fraction of the joint velocity limits}
goal: {event: event1}   # scored by event 1's rules (nothing is guessed from the scene's name)
root:
  sequence:
    - calibrate: {}
    - detect: {}
    - select_block: {where: {region: positive_half}, order_by: distance, into: target}
    - pickup: {block: $target, strategy: $strategy, speed: $speed}
    - plan_slot: {for: $target, layout: {by_size: {}}, into: slot}
    - place: {at: $slot, strategy: $strategy, speed: $speed}
