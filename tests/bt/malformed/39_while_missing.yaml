root:
  until: {child: success}
