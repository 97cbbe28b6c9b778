root:
  retyr: {attempts: 3, child: success}
