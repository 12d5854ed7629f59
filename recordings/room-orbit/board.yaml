# arlux board file (Kalibr AprilGrid keys, metres)
target_type: aprilgrid
tagCols: 6
tagRows: 5
tagSize: 0.03
tagSpacing: 0.3
tagFamily: tag36h11
borderBits: 1
firstId: 0
