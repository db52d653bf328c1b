#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (fuzz/corpus/TARGET/): small valid inputs of every
variant each reader accepts. Run from the repository root: python3 fuzz/make_seeds.py."""
import os
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "fuzz", "corpus")
SEP = b"\n--- next file ---\n"


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def lzf_literals(raw):
    """LZF stream of literal runs only (valid for any decoder), plus one back reference."""
    out = bytearray()
    for i in range(0, len(raw), 32):
        chunk = raw[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


POINTS = [(1.0 * i, -2.0 + i, 0.5 * i * i) for i in range(6)]

# ---------------------------------------------------------------------------------------- PCD
head = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        "WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {kind}\n")
n = len(POINTS)
put("fuzz_cloud_pcd", "ascii.pcd",
    head.format(n=n, kind="ascii") + "".join("%g %g %g\n" % p for p in POINTS) + "nan nan nan\n"
    .replace("nan nan nan\n", ""))
binary = b"".join(struct.pack("<3f", *p) for p in POINTS)
put("fuzz_cloud_pcd", "binary.pcd", head.format(n=n, kind="binary").encode() + binary)
# Field-major for binary_compressed.
soa = b"".join(struct.pack("<%df" % n, *[p[k] for p in POINTS]) for k in range(3))
comp = lzf_literals(soa)
put("fuzz_cloud_pcd", "compressed.pcd",
    head.format(n=n, kind="binary_compressed").encode() + struct.pack("<II", len(comp), len(soa))
    + comp)
lscan_head = ("# .PCD v0.7 - Point Cloud Data file format (lscan: base frame, mm)\nVERSION 0.7\n"
              "FIELDS x y z frame line intensity width\nSIZE 4 4 4 4 2 1 4\nTYPE F F F U U U F\n"
              "COUNT 1 1 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
              "DATA binary\n")
put("fuzz_cloud_pcd", "lscan.pcd", lscan_head.encode() + b"".join(
    struct.pack("<3fIHBf", *POINTS[i], i, 7 * i, 200, 3.5) for i in range(3)))
put("fuzz_cloud_pcd", "mixed.pcd",
    "VERSION .7\nFIELDS x y z rgb\nSIZE 8 8 8 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
    "POINTS 2\nDATA ascii\n1 2 3 255\n4 5 6 0\n")

# ---------------------------------------------------------------------------------------- PLY
xyz = "property float x\nproperty float y\nproperty float z\n"
put("fuzz_cloud_ply", "ascii.ply",
    "ply\nformat ascii 1.0\ncomment seed\nelement vertex %d\n%sproperty uchar red\nend_header\n"
    % (n, xyz) + "".join("%g %g %g 255\n" % p for p in POINTS))
put("fuzz_cloud_ply", "binary.ply",
    ("ply\nformat binary_little_endian 1.0\nelement vertex %d\n%send_header\n" % (n, xyz)).encode()
    + binary)
put("fuzz_cloud_ply", "big_endian.ply",
    ("ply\nformat binary_big_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
     "element vertex %d\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
     % n).encode() + b"\x03" + struct.pack(">3i", 0, 1, 2)
    + b"".join(struct.pack(">3d", *p) for p in POINTS))

# --------------------------------------------------------------------------------------- mesh
tri = [(0, 0, 0), (10, 0, 0), (0, 10, 0), (0, 0, 10)]
faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
stl = "solid seed\n"
for f in faces:
    stl += " facet normal 0 0 0\n  outer loop\n"
    for i in f:
        stl += "   vertex %g %g %g\n" % tri[i]
    stl += "  endloop\n endfacet\n"
stl += "endsolid seed\n"
put("fuzz_mesh_stl", "ascii.stl", stl)
bstl = b"lscan seed".ljust(80, b"\0") + struct.pack("<I", len(faces))
for f in faces:
    bstl += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *tri[i]) for i in f) + b"\0\0"
put("fuzz_mesh_stl", "binary.stl", bstl)
put("fuzz_mesh_ply", "ascii.ply",
    "ply\nformat ascii 1.0\nelement vertex 4\n%selement face 4\n"
    "property list uchar int vertex_indices\nend_header\n" % xyz
    + "".join("%g %g %g\n" % v for v in tri) + "".join("3 %d %d %d\n" % f for f in faces))
put("fuzz_mesh_ply", "binary.ply",
    ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n%selement face 4\n"
     "property list uchar int vertex_indices\nend_header\n" % xyz).encode()
    + b"".join(struct.pack("<3f", *v) for v in tri)
    + b"".join(b"\x03" + struct.pack("<3i", *f) for f in faces))
put("fuzz_mesh_obj", "tetra.obj",
    "# seed\no tetra\n" + "".join("v %g %g %g\n" % v for v in tri) + "vn 0 0 1\n"
    + "".join("f %d/1/1 %d//1 %d\n" % (f[0] + 1, f[1] + 1, f[2] + 1) for f in faces[:3])
    + "f -4 -3 -2 -1\n")

# ------------------------------------------------------------------------------ sensor model
K = ("camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
     "   data: [ 2.5e+03, 5.0e-03, 6.4e+02, 0., 2.5e+03, 5.1e+02, 0., 0., 1. ]\n")
T = ("T_end_cam: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
     "   data: [ 1., 0., 0., 141.9, 0., 1., 0., 75.8, 0., 0., 1., 51.6, 0., 0., 0., 1. ]\n")
put("fuzz_sensor_model", "lscan.yaml",
    "%YAML:1.0\n---\nformat_version: 1\ncalibration_date: \"2026-12-18T10:00:00Z\"\n"
    "lscan_version: \"0.1.0\"\nsource: seed\nimage_width: 1280\nimage_height: 1024\n" + K +
    "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
    "   data: [ -8.0e-02, 1.2e-01, 5.0e-04, -3.0e-04, 0. ]\n"
    "laser_plane: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
    "   data: [ 2.0e-02, 5.269e+00, 1.67335e+02 ]\n"
    "laser_plane_normal: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n"
    "   data: [ -3.7291917036418615e-03, -9.8245555432444842e-01, 1.8645958518209307e-01 ]\n"
    "laser_plane_distance_mm: 3.1201214686445546e+01\n" + T +
    "residuals:\n   reprojection_px: 0.1\nsigmas:\n   fx: 0.5\nwarnings:\n   - \"few views\"\n")
put("fuzz_sensor_model", "opencv.yaml",
    "%YAML:1.0\n---\ncalibration_time: \"Sun Dec 13 08:00:00 2026\"\nnframes: 12\n"
    "image_width: 640\nimage_height: 480\n" + K.replace("2.5e+03", "5.3e+02") +
    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 8\n   dt: f\n"
    "   data: [ -0.26, -0.03, 1.7e-03, -2.8e-04, 0.23, 0.01, -0.02, 0.03 ]\n"
    "avg_reprojection_error: 0.39\n")
put("fuzz_sensor_model", "no_directive.yaml",
    "image_width: 640\nimage_height: 480\ncamera_matrix: [ 500, 0, 320, 0, 500, 240, 0, 0, 1 ]\n"
    "distortion_coefficients: [ 0, 0, 0, 0 ]\nlaser_plane: [ 0., 1.5, 250. ]\n")

# ------------------------------------------------------------------- calibration dataset
dataset = ("format_version: 1\nboard:\n  type: chessboard\n  inner_corners: [11, 8]\n"
           "  square_mm: 10\nrobot_pose_format: axis_angle\nrobot_pose_unit: mm\n"
           "image_width: 1280\nimage_height: 1024\n")
captures = ("view,board_image,laser_image,target,x,y,z,rx,ry,rz\n"
            "0,board.png,,0,94.4,-354.3,620.4,1.2,2.88,0.013\n"
            "1,board.png,board.png,1,,,,,,\n")
put("fuzz_calibration_dataset", "chessboard", dataset.encode() + SEP + captures.encode())
put("fuzz_calibration_dataset", "circles",
    (dataset.replace("chessboard\n  inner_corners: [11, 8]\n  square_mm: 10",
                     "asymmetric_circles\n  grid: [4, 11]\n  pitch_mm: 20\n  inverted: true")
     .replace("axis_angle", "quaternion_wxyz").replace("mm\nimage", "m\nimage")).encode() + SEP
    + b"view,board_image,laser_image,target,x,y,z,qw,qx,qy,qz\n0,board.png,,0,0.1,0.2,0.3,1,0,0,0\n")
put("fuzz_csv_table", "captures.csv", captures)
put("fuzz_csv_table", "robot.csv", "\xef\xbb\xbft_ns,x,y,z,rx,ry,rz,scan_id\r\n"
    "1000, 1.5 ,2,3,0,0,0,1\r\n\r\n2000,-1e3,2,3,0.1,0,0,0\r\n")

# -------------------------------------------------------------------------- scan recording
sequence = ("format_version: 1\nwidth: 4\nheight: 2\npixel_format: mono8\nframe_count: 2\n"
            "frame_rate_hz: 93\nframes: frames.raw\nrobot_pose_format: {fmt}\n"
            "robot_pose_unit: mm\nrobot_clock_offset_ns: -1200\n")
frames = "frame,t_ns\n0,1000000\n1,11000000\n"
robot = ("t_ns,x,y,z,rx,ry,rz\n0,400,-100,600,0,3.1,0\n5000000,401,-100,600,0,3.1,0.01\n"
         "10000000,402,-100,600,0,3.1,0.02\n")
put("fuzz_scan_recording", "axis_angle",
    sequence.format(fmt="axis_angle").encode() + SEP + frames.encode() + SEP + robot.encode()
    + SEP + bytes(range(16)))
put("fuzz_scan_recording", "matrix_scan_id",
    sequence.format(fmt="matrix").encode() + SEP + frames.encode() + SEP
    + b"t_ns,m00,m01,m02,m03,m10,m11,m12,m13,m20,m21,m22,m23,m30,m31,m32,m33,scan_id\n"
      b"0,1,0,0,400,0,1,0,0,0,0,1,600,0,0,0,1,3\n" + SEP + bytes(16))

# ---------------------------------------------------------------------------- pose formats
put("fuzz_pose_formats", "identity_matrix",
    struct.pack("<16d", 1, 0, 0, 10, 0, 1, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1))
put("fuzz_pose_formats", "axis_angle", struct.pack("<16d", 400, -100, 600, 0, 3.1, 0.01,
                                                    *([0] * 10)))
put("fuzz_pose_formats", "quaternion", struct.pack("<16d", 1, 2, 3, 0.5, 0.5, 0.5, 0.5,
                                                    *([0] * 9)))
pose = ("%YAML:1.0\n---\nformat: lscan-pose\nformat_version: 1\ninput: scan.pcd\nmodel: prism.stl\n"
        "T_base_object: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
        "   data: [ 1., 0., 0., 600., 0., 1., 0., -20., 0., 0., 1., 5., 0., 0., 0., 1. ]\n"
        "fitness: 0.98\ninlier_rmse_mm: 0.05\ninlier_count: 9000\npoints: 9100\niterations: 12\n"
        "condition_ratio: 0.02\n")
put("fuzz_pose_file", "pose.yaml", pose)
put("fuzz_pose_file", "truth.yaml",
    pose + "truth_file: truth.yaml\ntruth_T_base_object: !!opencv-matrix\n   rows: 4\n"
    "   cols: 4\n   dt: d\n   data: [ 1., 0., 0., 600., 0., 1., 0., -20., 0., 0., 1., 5., 0., 0.,"
    " 0., 1. ]\n")

# -------------------------------------------------------------------------------- configs
for target, name in [("fuzz_config_pipeline", "pipeline.yaml"),
                     ("fuzz_config_registration", "registration.yaml"),
                     ("fuzz_config_line", "line.yaml"),
                     ("fuzz_config_scenario", "scenario-paper.yaml")]:
    with open(os.path.join(ROOT, "config", name), "rb") as f:
        put(target, name, f.read())

# ------------------------------------------------------------------------- robot line stream
# First byte: pose format (bits 0-1: axis_angle, euler_zyx_deg, quaternion_wxyz, matrix), bit 2:
# metres, bit 3: no scan id column (fuzz/fuzz_line_stream.cpp).
put("fuzz_line_stream", "axis_angle_mm",
    b"\x00t_ns,x,y,z,rx,ry,rz,scan_id\n# a comment\n\n1000,400,-100,600,0,3.1,0,1\n"
    b"2000000, 401.5 ,-100,600,0,3.1,0.01,1\r\n3000000,402,-100,600,0,3.1,0.02,0\n")
put("fuzz_line_stream", "euler_m_no_scan",
    b"\x0d5000,0.4,-0.1,0.6,180,0,90\n6000,0.41,-0.1,0.6,179.5,0.5,90\n")
put("fuzz_line_stream", "quaternion_mm",
    b"\x0210,1,2,3,0.5,0.5,0.5,0.5,7\n20,1,2,3,1,0,0,0,7\n")
put("fuzz_line_stream", "matrix_mm",
    b"\x0342,1,0,0,400,0,1,0,0,0,0,1,600,0,0,0,1,3\n")

# ------------------------------------------------------------------------------ RTDE packages
# First byte: bit 7 clear: digital output bit (index bits 0-5), set: int register (index % 48);
# second byte: the recipe id set up (fuzz/fuzz_rtde_packages.cpp).
def rtde(kind, payload):
    return struct.pack(">HB", 3 + len(payload), ord(kind)) + payload


def rtde_data(recipe, t_s, pose, scan):
    return rtde("U", struct.pack(">B7d", recipe, t_s, *pose) + scan)


text = rtde("M", bytes([5]) + b"hello" + bytes([3]) + b"ctl" + bytes([1]))
pose_m = (0.4, -0.1, 0.6, 0.0, 3.1, 0.0)
put("fuzz_rtde_packages", "bits",
    bytes([2, 1]) + text + rtde_data(1, 12.5, pose_m, struct.pack(">Q", 0))
    + rtde_data(1, 12.508, pose_m, struct.pack(">Q", 4)) + rtde("P", b"\x01")
    + rtde_data(1, 12.516, pose_m, struct.pack(">Q", 0)))
put("fuzz_rtde_packages", "register",
    bytes([0x80 | 3, 7]) + rtde_data(7, 100.0, pose_m, struct.pack(">i", 5))
    + rtde_data(7, 100.002, pose_m, struct.pack(">i", 0)) + text)

# ---------------------------------------------------------------------------- Modbus requests
# MBAP header (transaction, protocol 0, length, unit) + PDU, one connection's bytes
# (fuzz/fuzz_modbus_request.cpp; the server's unit id is 1).
def mb(tid, unit, pdu):
    return struct.pack(">HHHB", tid, 0, len(pdu) + 1, unit) + pdu


put("fuzz_modbus_request", "read_registers", mb(1, 1, struct.pack(">BHH", 3, 0, 32)))
put("fuzz_modbus_request", "coils",
    mb(2, 1, struct.pack(">BHH", 5, 1, 0xFF00)) + mb(3, 1, struct.pack(">BHH", 1, 0, 8))
    + mb(4, 1, struct.pack(">BHHBB", 15, 0, 3, 1, 0b101)))
put("fuzz_modbus_request", "refused",
    mb(5, 1, struct.pack(">BHH", 6, 2, 7)) + mb(6, 9, struct.pack(">BHH", 3, 0, 1))
    + mb(7, 1, struct.pack(">BHH", 4, 0, 1)) + mb(8, 1, struct.pack(">BHHBH", 16, 0, 1, 2, 5))
    + mb(9, 255, struct.pack(">BHH", 3, 40, 2)) + mb(10, 1, struct.pack(">B", 17)))

# ------------------------------------------------------------------- verification truth file
with open(os.path.join(OUT, "fuzz_sensor_model", "lscan.yaml"), "rb") as f:
    model = f.read()


def mat4(name, t):
    return ("   %s: !!opencv-matrix\n      rows: 4\n      cols: 4\n      dt: d\n      data: [ 1., 0., 0., %g,"
            " 0., 1., 0., %g, 0., 0., 1., %g, 0., 0., 0., 1. ]\n" % ((name,) + t))


views = "views:\n" + "".join(
    "  -\n     view: %d\n" % i + mat4("T_base_end", (400 + i, -100, 600))
    + mat4("T_base_target", (500, 0, 0)) for i in range(2))
put("fuzz_verification_truth", "truth.yaml", model + b"format: lscan-sim-truth\n" + views.encode())
