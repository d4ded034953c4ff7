// SPDX-License-Identifier: Apache-2.0
#pragma once
// The field web page of `rigcal capture --web` and `rigcal web`
// (docs/web-api.md; docs/formats.md, end of "Offline command line"):
//
//   GET  /                              the page (web/field_page.h)
//   GET  /api/status                    the source's status JSON, plus "report"
//                                       when a report.html lies beside the
//                                       latest result.json
//   GET  /api/cameras/<i>/preview.jpg   camera i's latest preview, detections drawn
//   GET  /report                        that report.html
//   POST /api/trigger                   takes an epoch now
//   POST /api/calibrate                 starts a calibration
//
// Nothing else is served: routes are matched whole against the decoded path,
// there is no directory mount, so "..", "%2e%2e" or an absolute path name no
// file; the report is opened only as a regular file (never through a
// symlink).
//
// Security: loopback by default; a non-loopback address needs a token, and
// then every request carries it (`?token=T` or `Authorization: Bearer T`).
// Without a token the Host header must name a loopback host (a page of
// another site cannot rebind its name to us), and a request from a browser
// whose Origin is not ours is refused (no cross-site POST).
//
// Load: HTTP is parsed by cpp-httplib. Accepted connections wait in an epoll
// "waiting room" until their request starts to arrive; only then does a
// worker take them, answer one request and close. A client that connects and
// sends nothing holds no worker and is closed after `idle_timeout_ms`; one
// that stalls mid-request is dropped after `read_timeout_ms`, and every
// request ends within `request_deadline_ms`. At most `max_connections` are
// held at once; more are closed on arrival. Request bodies are limited to
// `max_body_bytes`, the request line and headers to cpp-httplib's 8 KiB.

#include <memory>
#include <string>

#include "util/expected.h"

namespace rigcal::web {

// What the page shows and drives: a capture in this process, or rigcald over
// its control socket. Called on the server's workers, several at once.
class FieldSource {
 public:
  virtual ~FieldSource() = default;
  // The status JSON text (rigcald's "status" reply); an error when the
  // source cannot be reached.
  virtual Expected<std::string> Status() = 0;
  // Camera `index`'s latest preview as JPEG bytes with its detections drawn;
  // an error with code ENOENT when it has none (yet, or no such camera).
  virtual Expected<std::string> PreviewJpeg(int index) = 0;
  // The replies (JSON text) of "trigger" and "calibrate".
  virtual Expected<std::string> Trigger() = 0;
  virtual Expected<std::string> Calibrate() = 0;
};

struct WebOptions {
  std::string host = "127.0.0.1";
  int port = 8080;    // 0: a free port (see FieldWebServer::port)
  std::string token;  // required for a non-loopback host
  int workers = 4;    // threads that answer requests
  int max_connections = 64;
  int max_connections_per_client = 32;  // waiting, by address: one client cannot hold them all
  int head_timeout_ms = 3000;           // from a request's first byte to its whole head
  int idle_timeout_ms = 10000;
  int read_timeout_ms = 2000;
  int request_deadline_ms = 10000;  // a trigger waits for its epoch to be stored
  size_t max_body_bytes = 4096;

  // Empty when usable; otherwise what is wrong ("--web 0.0.0.0:8080 is not
  // a loopback address: give --web-token").
  Status Validate() const;
};

// "127.0.0.1:8080", "localhost:0", "[::1]:8080", "0.0.0.0:8080" -> host and
// port (the other options keep their defaults).
Expected<WebOptions> ParseWebAddress(const std::string& address);

// 127.0.0.0/8, ::1 and "localhost".
bool IsLoopbackHost(const std::string& host);

class FieldWebServer {
 public:
  // Binds and serves on threads of its own; `source` must outlive the server.
  static Expected<std::unique_ptr<FieldWebServer>> Start(WebOptions options, FieldSource* source);
  ~FieldWebServer();  // stops serving, closes every connection

  FieldWebServer(const FieldWebServer&) = delete;
  FieldWebServer& operator=(const FieldWebServer&) = delete;

  int port() const;
  // Where to point a browser: http://HOST:PORT/ (with ?token=T when set).
  std::string url() const;

  class Impl;

 private:
  explicit FieldWebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rigcal::web
