#pragma once
// Image output at the edge of the core: PNG (8-bit) and EXR (float) through
// OpenImageIO when built with it; raw RGBA float + JSON sidecar always.
#include <string>

#include "tvray/base/image.hpp"

namespace tvray {

// Expands an output pattern for time step `step`: "%03d"-style printf
// integer conversions, or runs of '#' (one '#' per digit, zero padded). A
// pattern with neither gets "_NNNN" before its extension when `series` is true.
std::string expand_output_pattern(const std::string& pattern, int step, bool series);

// Which formats this build writes: "png", "jpg"/"jpeg", "tif"/"tiff", "exr"
// (OIIO builds), "raw" (always).
bool image_format_supported(const std::string& extension);
// Whether the format holds 8-bit display bytes (png, jpg, tif).
bool image_format_is_8bit(const std::string& extension);

// Writes the image; the format follows the extension (.png, .jpg, .tif, .exr,
// .raw: raw RGBA float32 little endian plus NAME.json with
// width/height/channels). The 8-bit formats get the colour composited over
// `background` and are opaque, or with `background` null (transparent)
// straight colour and alpha (not .jpg); EXR and raw keep premultiplied RGBA.
// The image's description goes into the file (ImageDescription; a .raw's
// sidecar "description"). Written to a temporary name in the same folder
// and renamed, so a killed run never leaves a truncated image. Throws
// tvray::Error naming the file on any failure (folder not writable, ...).
void write_image(const Image& image, const std::string& path, const float background[3]);

// The description an image file holds (what write_image stored), "" when it
// has none or cannot be read.
std::string read_image_description(const std::string& path);

// The JSON sidecar of a .raw image: "frame_0001.raw" -> "frame_0001.json".
std::string raw_sidecar_path(const std::string& raw_path);

// Removes from `folder` the temporaries of write_image and
// ensure_output_folder whose writing process no longer exists (a run killed
// mid-write leaves them); returns how many. Never touches finished images.
int remove_stale_temporaries(const std::string& folder);

// Checks before a batch starts that `path`'s folder exists (creating it) and
// is writable; throws tvray::Error naming the folder otherwise.
void ensure_output_folder(const std::string& path);

}  // namespace tvray
