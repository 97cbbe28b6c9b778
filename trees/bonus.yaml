tree: bonus
doc: >
  To the sky: large blocks are handed in one at a time (in the positive half-plane; the sim's bonus
  scene hands the next one in once the last one is taken); each goes onto one stack at (140, -110) mm
  -- the band where a tall large stack stays reachable with a vertical gripper (6 high, top 228 mm).
  When no block is waiting, the tree waits `patience` and looks again; it ends when none has come.
  A grasp that misses re-detects and tries again.
params:
  strategy: adaptive
  patience: {default: "5 s", type: float, unit: s, min: 0, max: 120, doc: how long to wait for the next block}
goal: {event: bonus}   # scored by the competition's rules (armbt.scoring)
root:
  sequence:
    - calibrate: {}
    - while:
        condition:
          sequence:
            - detect: {}
            - selector:
                - blocks_remaining: {where: {region: positive_half, size: large}}
                - sequence:   # nothing handed in yet: wait, then look once more
                    - wait: $patience
                    - {detect: {}, name: look again}
                    - blocks_remaining: {where: {region: positive_half, size: large}}
        child:
          sequence:
            - retry:
                attempts: 3
                child:
                  selector:
                    - sequence:
                        - select_block: {where: {region: positive_half, size: large}, into: target}
                        - pickup: {block: $target, strategy: $strategy}
                    - sequence:   # missed: look again, then let retry try with the new block list
                        - {detect: {}, name: re-detect}
                        - failure: {reason: grasp failed - re-detected}
            - plan_slot: {for: $target, layout: {stack: {at: [[0.14, -0.11]]}}, into: slot}
            - place: {at: $slot, strategy: $strategy}
    - selector:   # the goal as the camera sees it: never SUCCESS with it unmet -- and looked at again
        # before it is declared unmet (one frame's noise once read a placed block as a distractor)
        - goal_met: {layout: {stack: {at: [[0.14, -0.11]]}}}
        - sequence:
            - detect: {}
            - goal_met: {layout: {stack: {at: [[0.14, -0.11]]}}}
