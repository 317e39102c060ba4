// Turns a sequence of frames into an MP4 (H.264) by piping raw RGB into ffmpeg.
#pragma once

#include <string>
#include <vector>

#include "envs/vec_env.h"

namespace smarl::envs {

struct VideoOptions {
  int fps = 30;                   // the reference's videos run at 30 fps
  std::string ffmpeg = "ffmpeg";  // program name (looked up on PATH) or path
};

// Writes `frames` (all of one size, even width and height) to `path`. Throws core::IoError with a
// clear message when ffmpeg is missing or fails.
void write_mp4(const std::vector<Frame>& frames, const std::string& path,
               const VideoOptions& options = {});

// True if `program` names an executable file, directly or on PATH.
bool find_program(const std::string& program);

}  // namespace smarl::envs
