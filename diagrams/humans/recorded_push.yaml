# A recorded force profile (recorded_push.csv beside this file): the hand pushes
# the master tip up with up to 2 N for two seconds, then lets go.
type: RecordedForce
parameters:
  file: recorded_push.csv
  columns: [time, F_x, F_y]
