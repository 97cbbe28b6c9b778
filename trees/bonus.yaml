tree: bonus
doc: >
  To the sky: every large block handed in (in the positive half-plane) goes onto one stack at
  (140, -110) mm -- the band where a tall large stack stays reachable with a vertical gripper. Runs
  until no block is left to stack; a grasp that misses re-detects and tries again.
params:
  strategy: seed
root:
  sequence:
    - calibrate: {}
    - while:
        condition:
          sequence:
            - detect: {}
            - blocks_remaining: {where: {region: positive_half, size: large}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {region: positive_half, size: large}, into: target}
                        - home   # lift the parked elbow first: turning the waist in the park pose sweeps it through the outputs
                        - pickup: {block: $target, strategy: $strategy}
                    - sequence:   # missed: look again, then let retry try with the new block list
                        - {detect: {}, name: re-detect}
                        - failure: {reason: grasp failed - re-detected}
            - plan_slot: {for: $target, layout: {stack: {at: [[0.14, -0.11]]}}, into: slot}
            - place: {at: $slot, strategy: $strategy}
