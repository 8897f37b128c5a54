# What the UMN Thor flight 75 log (../shared/data/flight_logs/umn_thor_flight75) does not say about
# itself. Its magnetometer's y and z axes point left and up, not right and down like the IMU's:
# fitted over the GPS-aided part against the aircraft's own attitude, m_B = R_BN m_N + b leaves a
# residual of 0.104 with the axes as read and 0.010 with y and z reversed, and the field is then
# 0.166 north, 0.002 east, 0.53 down (inclination 73°, as in Minnesota):
#   python3 scripts/fit_mag_axes.py ../shared/data/flight_logs/umn_thor_flight75 212 577
# Without this file the navigator finds the same axes in flight (navigator.mag_orientation, at
# 274 s) and does not fuse the magnetometer before; with it, the magnetometer is fused from the
# start:
#   vigil run --dataset ../shared/data/flight_logs/umn_thor_flight75 \
#     --config config/datasets/umn_thor_flight75.yaml --out OUT
dataset:
  mag_axes: "x,-y,-z"
