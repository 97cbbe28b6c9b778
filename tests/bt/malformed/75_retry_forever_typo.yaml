root:
  retry: {attempts: forver, child: success}
