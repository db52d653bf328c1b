// The line's board and web server without a line: the board's bounded part list and clouds, the
// server's answers and status codes, the write-action token when bound beyond loopback, the cap
// on event streams, and the errors at start (port in use, a missing page file). A real HTTP
// client (cpp-httplib's) talks to the server on 127.0.0.1.
#include <httplib.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "apps/line/line_board.hpp"
#include "apps/line/web_server.hpp"

namespace lscan::apps {
namespace {

WebServerOptions loopbackOptions() {
  WebServerOptions o;
  o.port = 0;
  o.web_root = std::string(LSCAN_SOURCE_DIR) + "/apps/web";
  return o;
}

std::shared_ptr<BoardPart> part(std::int32_t id, std::size_t points) {
  auto p = std::make_shared<BoardPart>();
  p->part = id;
  p->registered = true;
  p->report_json = "{\"part\": " + std::to_string(id) + "}";
  p->cloud_object_mm.assign(points, Eigen::Vector3f(1, 2, 3));
  p->distance_mm.assign(points, 0.01f);
  return p;
}

TEST(LineBoard, PartsAreCountedInOrderAndOnlyRecentCloudsAreKept) {
  LineBoardOptions options;
  options.max_parts = 10;
  options.max_clouds = 3;
  LineBoard board(options);
  for (int k = 0; k < 12; ++k) board.addPart(part(k % 5, 4));  // part ids repeat, as after a restart
  const std::string all = board.partsJson(0);
  // The last 10 of 12: seq 3..12, oldest first.
  EXPECT_EQ(all.find("\"seq\": 2,"), std::string::npos);
  EXPECT_LT(all.find("\"seq\": 3,"), all.find("\"seq\": 12,"));
  EXPECT_EQ(board.partsJson(12), "[]");
  EXPECT_NE(board.partsJson(11).find("\"seq\": 12,"), std::string::npos);
  // The clouds of the last three parts (ids 4, 0, 1) only.
  EXPECT_TRUE(board.partCloudJson(1).has_value());
  EXPECT_TRUE(board.partCloudJson(4).has_value());
  EXPECT_FALSE(board.partCloudJson(3).has_value());
  EXPECT_NE(board.statusJson().find("\"last_seq\": 12"), std::string::npos);
}

TEST(LineBoard, WaitForChangeWakesOnAWrite) {
  LineBoard board;
  const long seen = board.version();
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    board.setState("running");
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_GT(board.waitForChange(seen, std::chrono::seconds(5)), seen);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4));
  writer.join();
}

TEST(WebServer, AnswersTheApiAndItsBadRequests) {
  LineBoard board;
  board.setState("running");
  board.addPart(part(7, 100));
  board.setModelJson("{\"vertices_mm\": [], \"triangles\": []}");
  WebServer server(loopbackOptions(), board);
  ASSERT_GT(server.port(), 0);
  httplib::Client client("127.0.0.1", server.port());
  auto status = client.Get("/api/status");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->status, 200);
  EXPECT_NE(status->body.find("\"state\": \"running\""), std::string::npos);
  EXPECT_EQ(client.Get("/api/parts/7")->status, 200);
  EXPECT_EQ(client.Get("/api/parts/8")->status, 404);
  EXPECT_EQ(client.Get("/api/parts/7/cloud")->status, 200);
  EXPECT_EQ(client.Get("/api/parts?since=-3")->status, 400);
  EXPECT_EQ(client.Get("/api/parts?since=0")->status, 200);
  EXPECT_EQ(client.Get("/api/nothing")->status, 404);
  auto page = client.Get("/");
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<canvas id=\"frame\""), std::string::npos);
  EXPECT_EQ(client.Get("/vendor/three.min.js")->status, 200);
  EXPECT_EQ(client.Post("/api/calibrate")->status, 501);  // no calibration hook
}

// A browser accepts brotli and gzip; the server sends every body as it is (compressing on the
// line's machine cost tens of megabytes and ~100 ms of CPU per live view, see web_server.cpp).
TEST(WebServer, SendsBodiesUncompressedToClientsThatAcceptCompression) {
  LineBoard board;
  board.setState("running");
  board.addPart(part(7, 5000));
  WebServer server(loopbackOptions(), board);
  httplib::Client client("127.0.0.1", server.port());
  const httplib::Headers accepts{{"Accept-Encoding", "gzip, deflate, br"}};
  for (const char* path : {"/", "/app.js", "/vendor/three.min.js", "/api/status", "/api/live",
                           "/api/parts?since=0", "/api/parts/7", "/api/parts/7/cloud"}) {
    SCOPED_TRACE(path);
    auto plain = client.Get(path);
    auto browser = client.Get(path, accepts);
    ASSERT_TRUE(plain);
    ASSERT_TRUE(browser);
    EXPECT_EQ(browser->status, 200);
    EXPECT_FALSE(browser->has_header("Content-Encoding"));
    EXPECT_EQ(browser->get_header_value("Content-Length"), std::to_string(browser->body.size()));
    if (std::string(path) != "/api/status") {  // the status's uptime moves between the two
      EXPECT_EQ(browser->body, plain->body);
    }
  }
  auto head = client.Head("/api/parts/7/cloud");
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
  EXPECT_TRUE(head->body.empty());
}

TEST(WebServer, CalibrationRequestsReachTheLine) {
  LineBoard board;
  std::atomic<int> calls{0};
  WebServer server(loopbackOptions(), board, [&] {
    ++calls;
    return std::string("calibration after the current part");
  });
  httplib::Client client("127.0.0.1", server.port());
  auto r = client.Post("/api/calibrate");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(calls.load(), 1);
}

TEST(WebServer, BeyondLoopbackWriteActionsNeedTheToken) {
  LineBoard board;
  WebServerOptions o = loopbackOptions();
  o.bind = "0.0.0.0";  // every address of this machine; the client still talks over loopback
  o.token = "s3cret";
  std::atomic<int> calls{0};
  WebServer server(o, board, [&] {
    ++calls;
    return std::string("ok");
  });
  httplib::Client client("127.0.0.1", server.port());
  EXPECT_EQ(client.Post("/api/calibrate")->status, 403);
  EXPECT_EQ(client.Post("/api/calibrate", {{"X-Lscan-Token", "wrong"}}, "", "text/plain")->status,
            403);
  EXPECT_EQ(calls.load(), 0);
  EXPECT_EQ(client.Post("/api/calibrate", {{"X-Lscan-Token", "s3cret"}}, "", "text/plain")->status,
            200);
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(client.Get("/api/status")->status, 200);  // reading needs no token
}

TEST(WebServer, EventStreamsAreCapped) {
  LineBoard board;
  WebServerOptions o = loopbackOptions();
  o.max_clients = 1;
  WebServer server(o, board);
  // The first stream stays open on its own thread until the second client has its answer.
  std::atomic<bool> first_has_event{false};
  std::atomic<bool> second_done{false};
  std::thread first([&] {
    httplib::Client c("127.0.0.1", server.port());
    c.Get("/api/events", [&](const char* data, std::size_t n) {
      if (std::string(data, n).find("event: status") != std::string::npos) first_has_event = true;
      if (!first_has_event.load()) return true;  // read on
      for (int i = 0; i < 250 && !second_done.load(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      return false;  // then close the stream
    });
  });
  for (int i = 0; i < 250 && !first_has_event.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(first_has_event.load());
  httplib::Client second("127.0.0.1", server.port());
  auto r = second.Get("/api/events");
  second_done = true;
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  first.join();
}

TEST(WebServer, StartErrorsNameTheCause) {
  LineBoard board;
  WebServer first(loopbackOptions(), board);
  WebServerOptions same = loopbackOptions();
  same.port = first.port();
  try {
    WebServer second(same, board);
    FAIL() << "a second server on the same port started";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(first.port())),
              std::string::npos)
        << e.what();
  }
  WebServerOptions no_page = loopbackOptions();
  no_page.web_root = "/nonexistent/web";
  try {
    WebServer server(no_page, board);
    FAIL() << "started without its page";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/web/index.html"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lscan::apps
