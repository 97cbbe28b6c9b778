root:
  retry: {attempts: 0, child: success}
