# The thesis' eleven-channel DAQ (Ch. 2.2.5, 2.3): what Simulink samples at 4096 Hz, in frame order.
# SI value = sign * unit_factor(units) * (sensitivity * raw - offset), then minus its mean over the
# first zero_window_s when zero: true (the thesis zeroes the string pots at their initial length).
# raw is volts here. If your Simulink model already multiplies by the sensitivities (as the thesis'
# did), set every sensitivity to 1 and keep the units. The sensitivities below are the instruments'
# NOMINAL ones (full-scale output / range); replace them with the numbers of your calibration sheets.
# start_value (engineering units) is what the channel reads at the start of a test; only the
# simulators of the DAQ (ris-twin daq-send, the shipped example recordings) use it.
name: thesis-11ch
sample_rate_hz: 4096
frame_channels: 11
zero_window_s: 0.05
datagram:                 # Simulink: [counter (uint32), 11 x double] per step, little-endian
  dtype: float64
  byte_order: little
  counter: uint32         # a Counter Free-Running block (uint32) packed first; none = no counter
  counter_unit: sample    # the counter is the index of the datagram's first sample
channels:
  - {index: 0, name: table_lvdt, quantity: d_long, units: in, sensitivity: 1.0,
     description: "MTS 244.50S actuator LVDT, +/-10 in at +/-10 V"}
  - {index: 1, name: table_accel, quantity: a_long, units: g, sensitivity: 5.0,
     description: "Endevco 7290E-R-D-10, 200 mV/g"}
  - {index: 2, name: string_pot_1, quantity: dl_1, units: in, sensitivity: 3.0, zero: true, start_value: 15.0,
     description: "UniMeasure P510-30 (30 in, 10 V excitation: 1/3 V per in), longitudinal"}
  - {index: 3, name: string_pot_2, quantity: dl_2, units: in, sensitivity: 3.0, zero: true, start_value: 15.0,
     description: "UniMeasure P510-30, transverse, leads along +e_L"}
  - {index: 4, name: string_pot_3, quantity: dl_3, units: in, sensitivity: 3.0, zero: true, start_value: 15.0,
     description: "UniMeasure P510-30, transverse"}
  - {index: 5, name: accel_1_long, quantity: a1_long, units: g, sensitivity: 5.0}
  - {index: 6, name: accel_1_trans, quantity: a1_trans, units: g, sensitivity: 5.0}
  - {index: 7, name: accel_1_vert, quantity: a1_vert, units: g, sensitivity: 5.0, start_value: 1.0,
     description: "a DC accelerometer's vertical axis reads 1 g at rest; not used by the twin"}
  - {index: 8, name: accel_2_long, quantity: a2_long, units: g, sensitivity: 5.0, sign: -1,
     description: "mounted reversed: the thesis averages a_long = (a_9 - a_12)/2"}
  - {index: 9, name: accel_2_trans, quantity: a2_trans, units: g, sensitivity: 5.0}
  - {index: 10, name: accel_2_vert, quantity: a2_vert, units: g, sensitivity: 5.0, start_value: 1.0}
