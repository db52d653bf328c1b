# A real cell's line: a GenICam camera through Aravis and a UR robot over RTDE. Ready for the
# twin served on loopback by `lscan simulate cell --serve config/cell.yaml`:
#   lscan run --config config/cell-loopback.yaml
# For a real cell change camera.id (see `lscan devices`), camera.clock, robot.host, the scan
# signal and the TCP offset. Keys as in config/line.yaml, plus camera: and robot: (documented
# here and in docs/formats.md, "Devices"). Every key is optional unless noted.
format_version: 1

calibration:
  mode: file                       # the sensor model of this camera on this robot
  file: ../build/line/calib.yaml   # (written by `lscan run --config config/cell.yaml`)

model: ../models/prism.stl
registration: registration.yaml

camera:
  type: genicam                    # twin (default) | genicam
  id: Aravis-Fake-LSCAN-TWIN       # device id, serial or IP address (`lscan devices`); "": first
  pixel_format: Mono8              # Mono8 | Mono10 | Mono12 | Mono16 | Mono10Packed |
                                   # Mono12Packed (scaled to 8 bits: the 8 most significant)
  roi_x: 0                         # region of interest; width/height 0: the sensor minus offsets
  roi_y: 0
  width: 1280                      # must match the sensor model's image size
  height: 1024
  exposure_us: 500                 # 0: as the camera is set
  # gain: 0                        # absent: as the camera is set (the camera's unit, often dB)
  frame_rate_hz: 93                # free_run: AcquisitionFrameRate; software: the trigger rate
  trigger: free_run                # free_run | software | line
  trigger_line: Line1              # trigger: line
  buffers: 16                      # [2, 1024] Aravis stream buffers (allocated once)
  timeout_ms: 1000                 # a wait this long without a buffer counts as a timeout
  lost_after_ms: 3000              # no frame this long: the camera is reopened (with back-off)
  packet_resend: true              # GigE Vision: request missing packets again
  packet_socket: false             # true: Aravis reads GVSP from a packet socket (root); Aravis'
                                   # in-process fake camera is only received through UDP sockets
  clock: realtime                  # fit: an online fit of the stamps to the arrivals, minus
                                   #   latency_us; offset: stamp + clock_offset_ns is the host's
                                   #   steady clock; realtime: stamp + clock_offset_ns is the
                                   #   host's realtime clock (PTP cameras; Aravis' fake camera)
  clock_offset_ns: 0
  latency_us: 0                    # fit: stamp -> arrival of the fastest frames
  stamp: exposure_start            # where in the exposure the camera stamps: exposure_start |
                                   # exposure_mid | exposure_end (Frame time = the mid-time)

robot:
  type: rtde                       # twin (default) | rtde | line_tcp | line_udp
  host: 127.0.0.1                  # the controller (line_udp: the address lscan binds)
  port: 30004                      # RTDE: 30004; required for line_tcp / line_udp
  frequency_hz: 125                # RTDE output frequency (CB3: 125, e-Series up to 500)
  scan_signal: digital_output      # RTDE: digital_output (bit scan_index high while sweeping)
  scan_index: 0                    #   | int_register (output_int_register_<scan_index> = scan id)
  tcp_offset_mm: [0, 0, 0]         # the controller's active TCP (flange -> TCP) as set on the
  tcp_offset_rotvec_rad: [0, 0, 0] #   pendant: actual_TCP_pose is moved back to the flange
  # variables: [actual_q]          # RTDE: further outputs set up after lscan's three, skipped
  clock: fit                       # fit: online fit of the robot's clock to the arrivals;
  clock_offset_ns: 0               #   offset: host steady clock = robot clock + clock_offset_ns
  stall_ms: 100                    # no sample this long: a stall (warned, counted)
  connect_timeout_ms: 2000
  backoff_max_ms: 5000             # reconnect back-off doubles from 100 ms up to this
  # line_tcp / line_udp: one CSV line per sample, t_ns,<pose columns>,scan_id
  # pose_format: axis_angle        # axis_angle | euler_zyx_deg | quaternion_wxyz | matrix
  # pose_unit: mm                  # mm | m
  # scan_id: true

line:
  stats_interval_s: 10             # also the devices' statistics lines
