# GPS for the whole flight (the consistency check of the GPS-aided filter).
sim:
  gps:
    available_until_s: -1
