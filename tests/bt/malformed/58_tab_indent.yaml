root:
  sequence:
	- home
