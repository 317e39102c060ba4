#include "envs/video.h"

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "core/errors.h"

namespace smarl::envs {

namespace {
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}
}  // namespace

bool find_program(const std::string& program) {
  if (program.empty()) return false;
  if (program.find('/') != std::string::npos) return access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  if (path == nullptr) return false;
  std::stringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) dir = ".";
    if (access((dir + "/" + program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

void write_mp4(const std::vector<Frame>& frames, const std::string& path,
               const VideoOptions& options) {
  if (frames.empty()) throw core::IoError("write_mp4 '" + path + "': no frames");
  const int width = frames[0].width, height = frames[0].height;
  if (width <= 0 || height <= 0 || width % 2 || height % 2) {
    throw core::IoError("write_mp4 '" + path + "': frames must have an even, positive size, got " +
                        std::to_string(width) + "x" + std::to_string(height));
  }
  for (const auto& frame : frames) {
    if (frame.width != width || frame.height != height ||
        frame.rgb.size() != static_cast<size_t>(width) * height * 3) {
      throw core::IoError("write_mp4 '" + path + "': frames differ in size");
    }
  }
  if (!find_program(options.ffmpeg)) {
    throw core::IoError("write_mp4 '" + path + "': ffmpeg not found ('" + options.ffmpeg +
                        "' is not an executable on PATH); install it, e.g. apt-get install ffmpeg");
  }
  std::ostringstream command;
  command << shell_quote(options.ffmpeg) << " -hide_banner -loglevel error -y -f rawvideo"
          << " -pix_fmt rgb24 -s " << width << "x" << height << " -r " << options.fps
          << " -i - -an -c:v libx264 -pix_fmt yuv420p -movflags +faststart " << shell_quote(path);
  // If ffmpeg exits early, a write must fail with EPIPE instead of killing the process.
  struct sigaction ignore = {}, previous = {};
  ignore.sa_handler = SIG_IGN;
  sigaction(SIGPIPE, &ignore, &previous);
  FILE* pipe = popen(command.str().c_str(), "w");
  if (pipe == nullptr) {
    sigaction(SIGPIPE, &previous, nullptr);
    throw core::IoError("write_mp4 '" + path + "': cannot start ffmpeg");
  }
  bool written = true;
  for (const auto& frame : frames) {
    if (std::fwrite(frame.rgb.data(), 1, frame.rgb.size(), pipe) != frame.rgb.size()) {
      written = false;
      break;
    }
  }
  const int status = pclose(pipe);
  sigaction(SIGPIPE, &previous, nullptr);
  if (!written || status != 0) {
    throw core::IoError("write_mp4 '" + path + "': ffmpeg failed (exit status " +
                        std::to_string(status) + ")");
  }
}

}  // namespace smarl::envs
