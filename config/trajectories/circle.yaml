# Waypoints from a CSV file: the shoulder and elbow trace a circle in joint space (circle.csv),
# then hold. For `qarmctl start FILE`; the CSV is read under the same rules as this file.
name: circle
trajectory:
  type: waypoints
  csv: circle.csv
