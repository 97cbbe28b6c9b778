params:
  spot: [0.15, -0.10]
root:
  sequence:
    - detect: {}
    - select_block: {into: target}
    - pickup: {block: $target}
    - plan_slot: {for: $target, layout: {stack: {position: $spot}}, into: slot}
    - place: {at: $slot}
