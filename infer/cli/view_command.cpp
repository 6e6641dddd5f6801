// `decouple view DIR`: serves the web viewer and the BVH and glTF (.glb) files of DIR on localhost.
//
// A deliberately small HTTP/1.0 server: loopback only, GET only, one request at a time, files
// from two roots (the built viewer and DIR), no paths with "..".

#include "cli/commands.h"

#include "core/file_io.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>

namespace decouple::cli {
namespace {

namespace fs = std::filesystem;

std::string content_type(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "text/javascript; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".css") return "text/css";
  if (ext == ".glb") return "model/gltf-binary";
  return "text/plain; charset=utf-8";
}

void send_all(int fd, const std::string& data) {
  std::size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<std::size_t>(n);
  }
}

void respond(int fd, int code, const std::string& type, const std::string& body) {
  const char* reason = code == 200 ? "OK" : code == 404 ? "Not Found" : "Bad Request";
  send_all(fd, "HTTP/1.0 " + std::to_string(code) + " " + reason + "\r\nContent-Type: " + type + "\r\nContent-Length: " +
                   std::to_string(body.size()) + "\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n" + body);
}

struct ViewOptions {
  std::string dir, viewer = DECOUPLE_VIEWER_DIR;
  int port = 8080;
};

// Answers one request: the viewer's files, the clip listing, or DIR's clips.
void serve(int client, const ViewOptions& o, const std::string& listing) {
  char buffer[4096];
  const ssize_t n = ::recv(client, buffer, sizeof buffer - 1, 0);
  std::string request(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
  std::string path;
  if (request.rfind("GET ", 0) == 0) path = request.substr(4, request.find(' ', 4) - 4);
  path = path.substr(0, path.find('?'));
  if (path.empty() || path.find("..") != std::string::npos) return respond(client, 400, "text/plain", "bad request\n");
  if (path == "/clips.json") return respond(client, 200, "application/json", listing);
  std::string file;
  if (path == "/")
    file = o.viewer + "/index.html";
  else if (path == "/viewer.js")
    file = o.viewer + "/viewer.js";
  else if (path.rfind("/three/", 0) == 0)
    file = o.viewer + "/node_modules" + path;
  else if (path.rfind("/clips/", 0) == 0)
    file = o.dir + "/" + path.substr(7);
  Result<std::string> body = file.empty() ? Result<std::string>(Error{""}) : read_file(file);
  if (body) return respond(client, 200, content_type(file), body.value());
  respond(client, 404, "text/plain", "not found\n");
}

Status run_view(const ViewOptions& o) {
  if (!fs::exists(o.viewer + "/index.html") || !fs::exists(o.viewer + "/node_modules/three/build/three.module.js"))
    return error_at("view", "the viewer is not built in '" + o.viewer + "' (cmake --build build --target viewer)");
  std::vector<std::string> clips;
  for (const auto& e : fs::directory_iterator(o.dir))
    if (e.is_regular_file() && (e.path().extension() == ".bvh" || e.path().extension() == ".glb"))
      clips.push_back(e.path().filename().string());
  std::sort(clips.begin(), clips.end());
  if (clips.empty()) return error_at(o.dir, "no .bvh or .glb files to show");
  nlohmann::json listing = nlohmann::json::array();
  // A clip's activity A per frame and joint (split writes expression.activity.csv) colours its joints.
  auto with_activity = [&o](nlohmann::json entry, const std::string& layer) {
    const std::string activity = layer + ".activity.csv";
    if (fs::is_regular_file(fs::path(o.dir) / activity)) entry["activity"] = "/clips/" + activity;
    return entry;
  };
  for (const std::string& clip : clips) {
    if (fs::path(clip).extension() == ".bvh") {
      listing.push_back(with_activity({{"name", clip}, {"url", "/clips/" + clip}}, fs::path(clip).stem().string()));
      continue;
    }
    // A .glb shows each of its animations (split --format glb: one per layer), the mesh with it.
    Result<std::vector<std::string>> animations = gltf_animation_names((fs::path(o.dir) / clip).string());
    if (!animations) return animations.status();
    for (std::size_t a = 0; a < animations.value().size(); ++a) {
      const std::string& name = animations.value()[a];
      listing.push_back(with_activity({{"name", clip + ": " + name}, {"url", "/clips/" + clip}, {"gltf", true}, {"animation", a}}, name));
    }
  }
  const std::string listing_text = listing.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);

  const int server = ::socket(AF_INET, SOCK_STREAM, 0);
  const int yes = 1;
  ::setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // localhost only
  address.sin_port = htons(static_cast<uint16_t>(o.port));
  if (server < 0 || ::bind(server, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 || ::listen(server, 16) != 0)
    return error_at("view", "cannot listen on 127.0.0.1:" + std::to_string(o.port) + " (" + std::strerror(errno) + ")");
  socklen_t length = sizeof address;
  ::getsockname(server, reinterpret_cast<sockaddr*>(&address), &length);
  std::cout << "serving " << clips.size() << " clips of " << o.dir << " at http://127.0.0.1:" << ntohs(address.sin_port) << "/"
            << std::endl;
  while (true) {
    const int client = ::accept(server, nullptr, nullptr);
    if (client < 0) continue;
    serve(client, o, listing_text);
    ::close(client);
  }
}

}  // namespace

void add_view_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<ViewOptions>();
  CLI::App* cmd =
      app.add_subcommand("view", "Serve the web viewer for the BVH and .glb files of a folder on localhost (e.g. a split's output)");
  cmd->add_option("dir", o->dir, "Folder whose .bvh files and .glb animations to show side by side")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--port", o->port, "Port on 127.0.0.1 (0 picks a free one)")->capture_default_str()->check(CLI::Range(0, 65535));
  cmd->add_option("--viewer", o->viewer, "The built viewer (index.html, viewer.js, node_modules/three)")->capture_default_str();
  cmd->callback(reporter.callback([o] { return run_view(*o); }));
}

}  // namespace decouple::cli
