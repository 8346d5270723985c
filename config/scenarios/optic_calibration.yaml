# optic_calibration (issue 11 item 5): the optic-flow calibration tool in simulation. Every
# simulated PX4Flow reads 9.5 % high (a lens refocused for 184 mm: ~730 px instead of 666.7) and
# optic_br's board is turned 90 + 3 degrees; px4flow_node does not know it. A suite of
#   optic_calibration_drive      a 50 s drive on static floor (forward, sideways, turning), the
#                                optic_calibration node writes results/optic_calibration_drive/
#                                optic_calibration.yaml; scored against the simulated errors:
#                                <sensor>.scale_error_pct, <sensor>.yaw_error_deg
#   optic_calibration_reference  a short flow_vs_truth (hold on the line, 2 x start/run/stop)
#                                with ideal sensors: the error-free RMSE
#   optic_calibration_check      the same with the errors and the calibration loaded by the
#                                px4flow_node: calibrated.rmse_ratio = its RMSE / the reference's
#   optic_calibration_uncalibrated the same without the calibration (uncalibrated.rmse_ratio):
#                                what the calibration corrects
# Targets: scale within 1 %, yaw within 1 degree, RMSE within 10 % of the error-free one.
# Format: experiments/README.md.
experiment:
  description: "Optic-flow calibration: +9.5 % scale on every sensor, optic_br's board at 93 deg"
  parts: [optic_calibration_drive, optic_calibration_reference, optic_calibration_check,
          optic_calibration_uncalibrated]
