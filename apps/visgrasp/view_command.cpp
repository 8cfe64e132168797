// visgrasp view RUN_DIR [--hand H] [--glb FILE] [--serve PORT]: writes RUN_DIR/viewer/
// (viz::WriteViewer), with --glb also a GLB scene (viz::WriteGlb), and,
// with --serve, serves that folder on 127.0.0.1 until interrupted (a minimal static HTTP/1.0
// server: GET and HEAD of the folder's own files, nothing else).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "options.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/viz/viewer.hpp"

namespace visgrasp::cli {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

const char* ContentType(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js") return "text/javascript; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".png") return "image/png";
  return "application/octet-stream";
}

void SendAll(int fd, const std::string& data) {
  size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<size_t>(n);
  }
}

// One request on `fd`: the first line only ("GET /path HTTP/1.x"); files under `root`.
void Answer(int fd, const fs::path& root) {
  std::string request;
  char buffer[4096];
  while (request.find("\r\n\r\n") == std::string::npos && request.size() < 16384) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    request.append(buffer, static_cast<size_t>(n));
  }
  std::istringstream line(request.substr(0, request.find("\r\n")));
  std::string method, target;
  line >> method >> target;
  auto reply = [&](const char* status, const char* type, const std::string& body, bool head) {
    SendAll(fd, std::string("HTTP/1.0 ") + status + "\r\nContent-Type: " + type +
                    "\r\nContent-Length: " + std::to_string(body.size()) +
                    "\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n" +
                    (head ? "" : body));
  };
  if (method != "GET" && method != "HEAD") {
    reply("405 Method Not Allowed", "text/plain", "only GET and HEAD\n", false);
    return;
  }
  std::string path = target.substr(0, target.find_first_of("?#"));
  if (path.empty() || path.back() == '/') path += "index.html";
  // Only the folder's own files: no "..", no hidden names.
  const fs::path rel = fs::path(path).relative_path().lexically_normal();
  bool ok = !rel.empty();
  for (const auto& part : rel) ok = ok && !part.empty() && part.string()[0] != '.';
  const fs::path file = root / rel;
  std::error_code ec;
  if (!ok || !fs::is_regular_file(file, ec)) {
    reply("404 Not Found", "text/plain", "not found\n", method == "HEAD");
    return;
  }
  std::ifstream in(file, std::ios::binary);
  std::ostringstream body;
  body << in.rdbuf();
  reply("200 OK", ContentType(file), body.str(), method == "HEAD");
}

int Serve(const fs::path& root, int port) {
  const int server = ::socket(AF_INET, SOCK_STREAM, 0);
  if (server < 0) core::ThrowIo("--serve", "cannot open a socket");
  const int one = 1;
  ::setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::bind(server, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(server, 16) != 0) {
    ::close(server);
    core::ThrowInvalid("", "--serve", std::to_string(port),
                       "cannot listen on 127.0.0.1 at that port (in use?)");
  }
  socklen_t len = sizeof addr;
  ::getsockname(server, reinterpret_cast<sockaddr*>(&addr), &len);
  std::printf("serving http://127.0.0.1:%d/ (Ctrl-C to stop)\n", ntohs(addr.sin_port));
  std::fflush(stdout);
  struct sigaction sa {};
  sa.sa_handler = OnSignal;  // no SA_RESTART: accept() returns on the signal
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  while (!g_stop) {
    const int client = ::accept(server, nullptr, nullptr);
    if (client < 0) continue;
    timeval timeout{5, 0};
    ::setsockopt(client, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    Answer(client, root);
    ::close(client);
  }
  ::close(server);
  return 0;
}

}  // namespace

Command AddViewCommand(CLI::App& app, const Globals& g) {
  struct Flags {
    std::string dir;
    viz::ViewerOptions options;
    int port = -1;
    std::string glb;
  };
  auto f = std::make_shared<Flags>();
  auto* cmd = app.add_subcommand(
      "view",
      "write RUN_DIR/viewer/index.html, a page that shows the run in a browser with no network "
      "(docs/viewer.md); --serve PORT also serves it on 127.0.0.1");
  cmd->add_option("run_dir", f->dir, "a run folder (visgrasp run --out, plan --out, ...)")
      ->required();
  cmd->add_option("--hand", f->options.hand,
                  "the hand's URDF or a shipped name, when result.json's grasp.hand.urdf is not "
                  "where it was");
  cmd->add_option("--glb", f->glb,
                  "also write the run as one binary glTF 2.0 file (object, reconstruction, the "
                  "hand at the grasp, contacts; y up; docs/formats.md)");
  cmd->add_option("--serve", f->port,
                  "serve the page on http://127.0.0.1:PORT/ until Ctrl-C (0: any free port)")
      ->check(CLI::Range(0, 65535));
  return {cmd, [f, &g] {
            if (!f->glb.empty()) {
              viz::WriteGlb(f->dir, f->glb, f->options);
              if (!g.quiet) std::printf("GLB scene: %s\n", f->glb.c_str());
            }
            const viz::ViewerReport r = viz::WriteViewer(f->dir, f->options);
            if (!g.quiet) {
              std::printf(
                  "viewer: %s (%d surface%s, %s, hand %d pieces over %d frame%s, %d cameras; "
                  "scene.js %.1f MB)\n",
                  r.index.c_str(), r.snapshots, r.snapshots == 1 ? "" : "s",
                  r.truth ? "the true object" : "no true object", r.hand_pieces, r.frames,
                  r.frames == 1 ? "" : "s", r.cameras, r.scene_bytes / 1e6);
              std::fflush(stdout);
            }
            if (f->port >= 0) return Serve(fs::path(r.index).parent_path(), f->port);
            return 0;
          }};
}

}  // namespace visgrasp::cli
