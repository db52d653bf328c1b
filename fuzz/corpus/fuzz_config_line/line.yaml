# The production line (`lscan run --config config/line.yaml`): calibration first, then parts are
# scanned one after another, one JSON line per part. Every key but format_version and model is
# optional; the values below are the built-in defaults unless noted. An unknown key, a value of
# the wrong type or out of its range is an error naming the file, line, key and allowed range.
# Paths are relative to this file's directory. Millimetres and seconds; degrees where a key says
# _deg.
format_version: 1                  # required; this lscan reads 1

calibration:
  mode: on_site                    # file: read `file`; on_site: capture (or read `dataset`),
                                   # calibrate, check the limits, write `file` (default: file)
  file: ../build/line/calib.yaml   # required: the sensor model read, or written on site
  dataset: ""                      # on_site only: a calibration dataset directory captured by the
                                   # robot (docs/formats.md); "": the paper's procedure on the twin
  limits:                          # an on-site calibration that misses one stops the line
    max_reprojection_rms_px: 0.5   # (0, 100] board reprojection RMS (refined)
    max_plane_rms_mm: 0.1          # (0, 100] stripe-point-to-laser-plane RMS (refined)
    max_hand_eye_sigma_mm: 0.5     # (0, 100] largest 1-sigma of T_end_cam's translation
    max_hand_eye_sigma_deg: 0.05   # (0, 10] largest 1-sigma of T_end_cam's rotation

model: ../models/prism.stl         # required: the CAD model each part is registered to (mm)
registration: registration.yaml    # "": registration defaults (see registration.yaml)

twin:                              # the live cell on the twin (sim/live_cell.hpp); not used with
                                   # --source
  scenario: ""                     # "": the paper's rig; else a scenario YAML (docs/twin.md)
  seed: 1                          # [0, 2^63) the whole cell (parts, noise) follows from it
  noise_free: false                # true: no sensor noise, no robot pose error
  parts: 0                         # [0, 1e9] parts, then the cell stops; 0: runs for ever
  exchange_s: 1.0                  # (0, 3600] between sweeps: robot returns, next part placed
  angle_min_deg: 0                 # [-360, 360] platform angle of a part, uniform in
  angle_max_deg: 360               # [-360, 360] [min, max)
  placement_offset_mm: 5           # [0, 10] part offset from the platform centre (a disc)

line:
  chunk_frames: 8                  # [1, 256] frames of a sweep run through the pipeline at once
  buffer_frames: 32                # [1, 4096] camera frames waiting at most
  overflow: drop_oldest            # block or drop_oldest: when frames wait beyond the buffer
                                   # (--as-fast-as-possible always blocks)
  threads: 0                       # [0, 256] frame pipeline threads; 0: all cores
  stats_interval_s: 10             # (0, 86400] statistics on stderr
  early_registration_share: 0.7    # [0, 1] once a sweep has this share of the previous sweeps'
                                   # frames (median), its cloud so far is registered in the
                                   # background; at the end ICP refines that pose on the whole
                                   # cloud (global again only if that fails). 0: global alignment
                                   # at the end of every sweep
  early_registration_first_sweep: true  # the first sweep after start-up (no previous sweeps): its
                                   # early registration starts once the cloud so far shows the
                                   # whole part with the platform around it (the sweep back on
                                   # the plane it started on, and the platform crop's own test
                                   # passing); false: global alignment at that sweep's end

results:                           # where every part goes (docs/formats.md, "Where the parts go")
  database: ../build/line/results.db  # the part log (SQLite, always written, before any network
                                   # output); its directory is created. Absent: build/line/
                                   # results.db in the working directory
  database_max_mb: 0               # [0, 1e9] a size cap; a full cap (or disk) stops the line; 0: none
  database_sync: full              # full: every part on disk before any output sees it (an
                                   # fsync per part); normal: no fsync per part, consistent after
                                   # a crash, the last parts may go with a power loss
  cell_id: cell1                   # letters, digits, _ - . (up to 64): part keys, MQTT topics
  mqtt:                            # lscan/<cell_id>/part (QoS 1), /status (retained), /stats
    enabled: false                 # true: publish (the broker may be down: parts wait in the log)
    host: 127.0.0.1                # a host name or an IP address
    port: 1883                     # [1, 65535]
    qos: 1                         # [0, 2] 1: the broker acknowledges every part
    keepalive_s: 10                # [5, 65535]
    client_id: ""                  # "": lscan-<cell_id>
    username: ""                   # "": no authentication
    password_file: ""              # with username: the password is the file's first line
    tls:                           # ca_file set: TLS, the broker's certificate checked against it
      ca_file: ""
      cert_file: ""                # a client certificate and its key (both or neither)
      key_file: ""
    tls_insecure: false            # true: no check of the broker's host name
    reconnect_min_s: 1             # [1, 3600] back-off after a lost connection, doubled up to
    reconnect_max_s: 30            # [1, 3600]
    max_inflight: 20               # [1, 65535] parts sent and not yet acknowledged, at most
  modbus:                          # a Modbus TCP server for the PLC (docs/formats.md register map)
    enabled: false
    host: 127.0.0.1                # the IPv4 address to listen on; 0.0.0.0: every interface
    port: 1502                     # [1, 65535] (502, Modbus' own, needs root)
    unit_id: 1                     # [0, 255] (255 is answered too)

http:                              # the line's web page and JSON API (docs/formats.md, "The
                                   # line's web page"); also `lscan run --http-port N`
  enabled: false                   # true: serve it
  bind: 127.0.0.1                  # this machine only; another address is an explicit choice,
                                   # and write actions then need the token
  port: 8080                       # [0, 65535]; 0: any free port (printed at start)
  token: ""                        # X-Lscan-Token for write actions when bound beyond loopback
  live_rate_hz: 5                  # [0, 60] live views per second at most (0: none)
  events_hz: 4                     # (0, 60] status events per second per client at most
  max_clients: 8                   # [1, 256] event streams at once
