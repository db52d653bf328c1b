// Modbus TCP requests (apps/line/modbus_server.hpp): the input is what a PLC sends on one
// connection, through a socket pair into ModbusServer::serveConnection — libmodbus' framing, then
// lscan's request handling on the server's registers, answered on the pair. One server (listening
// on 127.0.0.1, a free port) serves every input; the coils a request sets stay set, as on a line.
// A finding is a crash, a sanitizer report, a hang or a leak.
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>

#include "apps/line/modbus_server.hpp"
#include "fuzz/fuzz_support.hpp"

namespace {

lscan::apps::ModbusServer& server() {
  static lscan::apps::ModbusServer s("127.0.0.1", 0, 1);
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The input and the answers (at most 8 + 73 bytes per 8-byte request) stay within the pair's
  // socket buffers, so that neither side's write can block.
  if (size > 8192) return 0;
  lscan::apps::ModbusServer& s = server();
  int pair[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, pair) != 0) std::abort();
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(pair[1], data + written, size - written);
    if (n <= 0) std::abort();
    written += static_cast<std::size_t>(n);
  }
  ::shutdown(pair[1], SHUT_WR);
  s.serveConnection(pair[0]);
  ::close(pair[0]);
  ::close(pair[1]);
  return 0;
}
