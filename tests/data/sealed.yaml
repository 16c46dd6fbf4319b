# Test world: the point (100, 100, 10) sits in a closed room (walls, roof) with no way out.
buffer: 0.0
obstacles:
  - [80, 80, 0, 120, 90, 40]
  - [80, 110, 0, 120, 120, 40]
  - [80, 90, 0, 90, 110, 40]
  - [110, 90, 0, 120, 110, 40]
  - [80, 80, 30, 120, 120, 40]
