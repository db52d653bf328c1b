# The line's web page in a real browser (headless Chromium) against `lscan run` on the live twin,
# and its JSON API against the line's own JSON lines (web_page_test.sh says what is checked).
add_test(NAME web.page_in_browser
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/web_page_test.sh $<TARGET_FILE:lscan>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(web.page_in_browser PROPERTIES TIMEOUT 600 LABELS web)
# The board and the web server alone, with cpp-httplib's client on loopback.
lscan_add_test(test_web SOURCES web_server_test.cpp LIBS lscan::line_web PkgConfig::HTTPLIB
               LABELS web tsan)
# GCC 12 at -O1 reports a -Wstringop-overread false positive inside libstdc++'s std::string copy
# (char_traits.h) for the client's header map, like the -Warray-bounds ones tests/CMakeLists.txt
# turns off.
target_compile_options(test_web PRIVATE -Wno-stringop-overread)
