goal:
  layout: {stack: {at: [0.15, -0.1]}}
  were: {colour: red}
root: success
