# Where lscan run's parts go: the SQLite part log (its schema, migration, a full disk), MQTT
# against a real mosquitto broker the tests start on a free loopback port (broker outage, two
# cells, the password path, TLS with certificates made by the openssl command), the Modbus TCP
# server read and written by a libmodbus client (and one that leaves mid-request), and the line
# killed (SIGKILL) and stopped (SIGTERM) during a sweep; the pose covariance the same in the part
# JSON line, the part log and MQTT.
# The clients in the tests (libmosquitto, libmodbus, the sqlite3 shell) are the tests' own.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TEST_MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
pkg_check_modules(TEST_MODBUS REQUIRED IMPORTED_TARGET libmodbus)
lscan_add_test(test_line_outputs
  SOURCES part_log_test.cpp run_part_log_test.cpp mqtt_test.cpp modbus_test.cpp
          results_config_test.cpp line_faults_test.cpp covariance_outputs_test.cpp
  LIBS lscan::line_outputs PkgConfig::TEST_MOSQUITTO PkgConfig::TEST_MODBUS
  LABELS line_outputs tsan)
target_compile_definitions(test_line_outputs PRIVATE LSCAN_BIN="$<TARGET_FILE:lscan>")
add_dependencies(test_line_outputs lscan)
