tags:
  - {id: 3, size: 0.05, center: [0.1, 0.2], rotation: 90}
  - {id: 7, size: 0.04, center: [0.3, 0.2]}
tagFamily: tag25h9
