buffer: 10
obstacles:
  - [0, 0, -10, 10, 10, 20]
