// The translation unit that carries the tests' precompiled header (tests/CMakeLists.txt,
// lscan_test_pch): every test executable reuses it. It defines nothing.
