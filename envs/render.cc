#include "envs/render.h"

#include <cairo.h>

#include <algorithm>
#include <sstream>

#include "core/errors.h"

namespace smarl::envs {

namespace {
void set_color(cairo_t* cr, const Color& c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }

// Cairo's RGB24 (0x00RRGGBB words) to packed RGB bytes and back.
Frame frame_from_surface(cairo_surface_t* surface) {
  cairo_surface_flush(surface);
  Frame frame;
  frame.width = cairo_image_surface_get_width(surface);
  frame.height = cairo_image_surface_get_height(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const unsigned char* data = cairo_image_surface_get_data(surface);
  frame.rgb.resize(static_cast<size_t>(frame.width) * frame.height * 3);
  for (int y = 0; y < frame.height; ++y) {
    const auto* row = reinterpret_cast<const uint32_t*>(data + static_cast<size_t>(y) * stride);
    for (int x = 0; x < frame.width; ++x) {
      const uint32_t px = row[x];
      uint8_t* out = &frame.rgb[(static_cast<size_t>(y) * frame.width + x) * 3];
      out[0] = static_cast<uint8_t>((px >> 16) & 0xff);
      out[1] = static_cast<uint8_t>((px >> 8) & 0xff);
      out[2] = static_cast<uint8_t>(px & 0xff);
    }
  }
  return frame;
}
}  // namespace

std::string unsafe_agents_text(const std::vector<int>& unsafe_agents) {
  std::ostringstream text;
  text << "Unsafe: [";
  for (size_t u = 0; u < unsafe_agents.size(); ++u) text << (u ? ", " : "") << unsafe_agents[u];
  text << "]";
  return text.str();
}

Frame render_scene(const RenderScene& scene) {
  SMARL_CHECK(scene.width > 0 && scene.height > 0, "frame size must be positive");
  cairo_surface_t* surface =
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, scene.width, scene.height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  // World -> pixels, y up, with a small border.
  const double border = 0.03 * std::min(scene.width, scene.height);
  const double scale = (std::min(scene.width, scene.height) - 2 * border) / scene.area_size;
  cairo_save(cr);
  cairo_translate(cr, border, scene.height - border);
  cairo_scale(cr, scale, -scale);
  const double pixel = 1.0 / scale;

  cairo_rectangle(cr, 0, 0, scene.area_size, scene.area_size);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.5 * pixel);
  cairo_stroke(cr);
  cairo_rectangle(cr, 0, 0, scene.area_size, scene.area_size);
  cairo_clip(cr);

  for (const auto& polygon : scene.polygons) {
    if (polygon.points.empty()) continue;
    cairo_move_to(cr, polygon.points[0].x(), polygon.points[0].y());
    for (size_t k = 1; k < polygon.points.size(); ++k) {
      cairo_line_to(cr, polygon.points[k].x(), polygon.points[k].y());
    }
    cairo_close_path(cr);
    set_color(cr, polygon.color);
    cairo_fill(cr);
  }
  cairo_set_line_width(cr, 1.0 * pixel);
  for (const auto& segment : scene.segments) {
    cairo_move_to(cr, segment.from.x(), segment.from.y());
    cairo_line_to(cr, segment.to.x(), segment.to.y());
    set_color(cr, segment.color);
    cairo_stroke(cr);
  }
  for (const auto& point : scene.points) {
    cairo_arc(cr, point.at.x(), point.at.y(), 2.0 * pixel, 0, 2 * M_PI);
    set_color(cr, point.color);
    cairo_fill(cr);
  }
  for (const auto& disc : scene.discs) {
    cairo_arc(cr, disc.center.x(), disc.center.y(), disc.radius, 0, 2 * M_PI);
    set_color(cr, disc.color);
    cairo_fill(cr);
  }
  cairo_restore(cr);

  // Labels and text in pixel coordinates.
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, std::max(8.0, 0.022 * scene.height));
  cairo_set_source_rgb(cr, 1, 1, 1);
  for (const auto& disc : scene.discs) {
    if (disc.label.empty()) continue;
    cairo_text_extents_t extents;
    cairo_text_extents(cr, disc.label.c_str(), &extents);
    const double px = border + disc.center.x() * scale;
    const double py = scene.height - border - disc.center.y() * scale;
    cairo_move_to(cr, px - extents.width / 2 - extents.x_bearing,
                  py - extents.height / 2 - extents.y_bearing);
    cairo_show_text(cr, disc.label.c_str());
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_font_extents_t font;
  cairo_font_extents(cr, &font);
  cairo_move_to(cr, border + 4, border + font.ascent + 2);
  cairo_show_text(cr, scene.text_top_left.c_str());
  cairo_text_extents_t right;
  cairo_text_extents(cr, scene.text_top_right.c_str(), &right);
  cairo_move_to(cr, scene.width - border - 4 - right.x_advance, border + font.ascent + 2);
  cairo_show_text(cr, scene.text_top_right.c_str());

  cairo_destroy(cr);
  Frame frame = frame_from_surface(surface);
  cairo_surface_destroy(surface);
  return frame;
}

void write_png(const Frame& frame, const std::string& path) {
  SMARL_CHECK(frame.width > 0 && frame.height > 0 &&
                  frame.rgb.size() == static_cast<size_t>(frame.width) * frame.height * 3,
              "write_png: malformed frame");
  cairo_surface_t* surface =
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, frame.width, frame.height);
  cairo_surface_flush(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  for (int y = 0; y < frame.height; ++y) {
    auto* row = reinterpret_cast<uint32_t*>(data + static_cast<size_t>(y) * stride);
    for (int x = 0; x < frame.width; ++x) {
      const uint8_t* in = &frame.rgb[(static_cast<size_t>(y) * frame.width + x) * 3];
      row[x] = (uint32_t{in[0]} << 16) | (uint32_t{in[1]} << 8) | uint32_t{in[2]};
    }
  }
  cairo_surface_mark_dirty(surface);
  const cairo_status_t status = cairo_surface_write_to_png(surface, path.c_str());
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw core::IoError("cannot write PNG '" + path + "': " + cairo_status_to_string(status));
  }
}

Frame read_png(const std::string& path) {
  cairo_surface_t* png = cairo_image_surface_create_from_png(path.c_str());
  const cairo_status_t status = cairo_surface_status(png);
  if (status != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(png);
    throw core::IoError("cannot read PNG '" + path + "': " + cairo_status_to_string(status));
  }
  // Composited over white, so that a transparent pixel reads as the page it would be shown on.
  cairo_surface_t* surface = cairo_image_surface_create(
      CAIRO_FORMAT_RGB24, cairo_image_surface_get_width(png), cairo_image_surface_get_height(png));
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_source_surface(cr, png, 0, 0);
  cairo_paint(cr);
  cairo_destroy(cr);
  Frame frame = frame_from_surface(surface);
  cairo_surface_destroy(surface);
  cairo_surface_destroy(png);
  return frame;
}

}  // namespace smarl::envs
