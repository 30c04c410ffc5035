// preview.h -- a picture of a conversion in texture space (the CLI's --preview FILE.png).
//
// Draws, over the base-colour texture of one material of the original:
//   * the original's UV layout (its triangles' UV edges), faintly;
//   * every output triangle of that material at its transferred UVs, filled and outlined in a
//     colour from green (0 texels) through yellow to red (PreviewOptions::redAt texels or more)
//     by the largest texel error of its 4 quality samples (quality.h);
//   * the output's chart boundaries (UV edges used by one output triangle only: seams and open
//     borders; UVs within 1/8 texel count as equal), as thick dark lines;
//   * a red ring around every output triangle at or over redAt texels (slivers are hard to see).
// The texture is dimmed so the overlay reads on any texture. Texture coordinates go through the
// material's KHR_texture_transform when it has one; u runs left to right and v top to bottom,
// as glTF samples images. A triangle outside [0,1]^2 is shifted by whole periods so its
// centroid lies inside (REPEAT); the rest is clipped at the image border.
//
// Decodes the texture with stb_image (PNG, JPEG, BMP, GIF, TGA, ...); KTX2 and WebP textures,
// and materials without a base-colour texture, are drawn over a plain grey square instead.
// Writes PNG with stb_image_write. Never prints; failures come back as a Status.
#pragma once
#include <string>
#include <vector>

#include "uvpreserve/gltf.h"
#include "uvpreserve/status.h"

namespace uvp {

struct PreviewOptions {
  int material = -1;      // original material to draw; -1: the first one an output primitive uses
  int maxSize = 1024;     // longest side of the picture in pixels (the texture is scaled to it)
  double redAt = 1.0;     // texel error drawn fully red (0 is green, redAt / 2 yellow)
  bool drawOriginal = true;    // the original's UV layout, faintly
  bool drawBoundaries = true;  // the output's chart boundaries
  bool antialias = false;      // anti-aliased lines (a PNG about twice as large)
};

struct PreviewImage {
  int width = 0, height = 0;
  std::vector<unsigned char> rgba;  // width * height * 4 bytes, row 0 at the top
  int material = -1;                // the material drawn
  bool textureDecoded = false;      // false when drawn over grey (no decodable base colour)
  size_t trianglesDrawn = 0;        // output triangles drawn
};

// Renders the preview of `output` (the output primitives, e.g. ConvertResult::primitives) over
// `original` (the loaded original scene, which holds the texture bytes).
// Needs: `sampleErrors` empty (triangles are then drawn neutral blue) or one vector per output
// primitive with 4 errors per triangle (or none, for a primitive without UVs), as
// ConvertResult::sampleErrors holds them.
// Returns: success with `image` filled; InvalidInput when no output primitive has UVs and a
// material, when options.material is out of range, or when sampleErrors does not match.
Status renderPreview(const LoadedScene& original, const std::vector<OutputPrimitive>& output,
                     const std::vector<std::vector<double>>& sampleErrors, const PreviewOptions& options,
                     PreviewImage& image);

// The colour renderPreview gives an error of `texels` (RGB, 0..255): green at 0, yellow at
// redAt / 2, red from redAt on, in 11 steps of redAt / 10 (rounded); infinite or NaN errors are red.
void previewErrorColour(double texels, double redAt, unsigned char rgb[3]);

// Writes `image` as PNG to `path` atomically (temporary file in the same folder, renamed).
// Returns OutputFailed naming the file when it cannot be written.
Status writePreviewPng(const std::string& path, const PreviewImage& image);

// Same, into memory.
Status encodePreviewPng(const PreviewImage& image, std::vector<unsigned char>& png);

}  // namespace uvp
