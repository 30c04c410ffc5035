// The texture-space preview: the original's base colour, its UV layout, the output's UV triangles
// coloured by texel error and the output's chart boundaries. Plain software rasterisation.
#include "uvpreserve/preview.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <utility>

#include "document.h"

namespace uvp {

namespace {

struct Rgb {
  float r, g, b;
};

class Canvas {
 public:
  Canvas(int w, int h, bool antialias) : w_(w), h_(h), antialias_(antialias), px_(size_t(w) * size_t(h) * 3, 0.5f) {}
  int width() const { return w_; }
  int height() const { return h_; }
  float* at(int x, int y) { return &px_[(size_t(y) * size_t(w_) + size_t(x)) * 3]; }

  void blend(int x, int y, const Rgb& c, float alpha) {
    if (x < 0 || y < 0 || x >= w_ || y >= h_ || alpha <= 0) return;
    float* p = at(x, y);
    p[0] += (c.r - p[0]) * alpha;
    p[1] += (c.g - p[1]) * alpha;
    p[2] += (c.b - p[2]) * alpha;
  }

  // Pixel centres inside the triangle (either winding).
  void fillTriangle(glm::dvec2 a, glm::dvec2 b, glm::dvec2 c, const Rgb& colour, float alpha) {
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (!(std::abs(area) > 1e-12)) return;
    if (area < 0) std::swap(b, c);
    const int x0 = std::max(0, int(std::floor(std::min({a.x, b.x, c.x}))));
    const int x1 = std::min(w_ - 1, int(std::ceil(std::max({a.x, b.x, c.x}))));
    const int y0 = std::max(0, int(std::floor(std::min({a.y, b.y, c.y}))));
    const int y1 = std::min(h_ - 1, int(std::ceil(std::max({a.y, b.y, c.y}))));
    auto edge = [](const glm::dvec2& p, const glm::dvec2& q, double x, double y) {
      return (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x);
    };
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        if (edge(a, b, px, py) >= 0 && edge(b, c, px, py) >= 0 && edge(c, a, px, py) >= 0)
          blend(x, y, colour, alpha);
      }
  }

  // A segment `width` pixels wide; anti-aliased, or crisp (fewer colours, a much smaller PNG).
  void line(const glm::dvec2& a, const glm::dvec2& b, const Rgb& colour, float alpha, double width) {
    const double r = width / 2 + 0.5;
    const int x0 = std::max(0, int(std::floor(std::min(a.x, b.x) - r)));
    const int x1 = std::min(w_ - 1, int(std::ceil(std::max(a.x, b.x) + r)));
    const int y0 = std::max(0, int(std::floor(std::min(a.y, b.y) - r)));
    const int y1 = std::min(h_ - 1, int(std::ceil(std::max(a.y, b.y) + r)));
    const glm::dvec2 d = b - a;
    const double len2 = glm::dot(d, d);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const glm::dvec2 p(x + 0.5, y + 0.5);
        const double t = len2 > 0 ? std::clamp(glm::dot(p - a, d) / len2, 0.0, 1.0) : 0.0;
        const double dist = glm::length(p - (a + t * d));
        double cover = std::clamp(width / 2 + 0.5 - dist, 0.0, 1.0);
        if (!antialias_) cover = cover >= 0.5 ? 1.0 : 0.0;
        if (cover > 0) blend(x, y, colour, float(alpha * cover));
      }
  }

  void toRgba(std::vector<unsigned char>& out) const {
    out.resize(size_t(w_) * size_t(h_) * 4);
    for (size_t i = 0, n = size_t(w_) * size_t(h_); i < n; ++i) {
      for (int k = 0; k < 3; ++k)
        out[4 * i + size_t(k)] = (unsigned char)std::lround(std::clamp(px_[3 * i + size_t(k)], 0.0f, 1.0f) * 255.0f);
      out[4 * i + 3] = 255;
    }
  }

 private:
  int w_, h_;
  bool antialias_;
  std::vector<float> px_;
};

// The encoded bytes of the material's base-colour image, or empty.
std::vector<unsigned char> baseColourBytes(const LoadedScene& original, int material) {
  if (!original.document) return {};
  const tinygltf::Model& m = original.document->model;
  if (material < 0 || size_t(material) >= m.materials.size()) return {};
  const int texture = m.materials[size_t(material)].pbrMetallicRoughness.baseColorTexture.index;
  if (texture < 0 || size_t(texture) >= m.textures.size()) return {};
  const int source = m.textures[size_t(texture)].source;
  if (source < 0 || size_t(source) >= m.images.size()) return {};
  const tinygltf::Image& image = m.images[size_t(source)];
  if (!image.image.empty()) return image.image;
  if (image.bufferView >= 0 && size_t(image.bufferView) < m.bufferViews.size()) {
    const tinygltf::BufferView& view = m.bufferViews[size_t(image.bufferView)];
    if (view.buffer >= 0 && size_t(view.buffer) < m.buffers.size() &&
        view.byteOffset + view.byteLength <= m.buffers[size_t(view.buffer)].data.size()) {
      const auto& data = m.buffers[size_t(view.buffer)].data;
      return {data.begin() + std::ptrdiff_t(view.byteOffset),
              data.begin() + std::ptrdiff_t(view.byteOffset + view.byteLength)};
    }
  }
  return {};
}

struct Texture {
  int w = 0, h = 0;
  std::vector<unsigned char> rgba;
  // Nearest texel (texels stay visible as squares, and the PNG stays small), in [0,1].
  Rgb sample(double x, double y) const {
    const int xi = std::clamp(int(x), 0, w - 1), yi = std::clamp(int(y), 0, h - 1);
    const unsigned char* p = &rgba[(size_t(yi) * size_t(w) + size_t(xi)) * 4];
    return {p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f};
  }
};

bool decode(const std::vector<unsigned char>& bytes, Texture& tex) {
  if (bytes.empty() || bytes.size() > size_t(std::numeric_limits<int>::max())) return false;
  int w = 0, h = 0, comp = 0;
  unsigned char* pixels = stbi_load_from_memory(bytes.data(), int(bytes.size()), &w, &h, &comp, 4);
  if (!pixels) return false;
  tex.w = w;
  tex.h = h;
  tex.rgba.assign(pixels, pixels + size_t(w) * size_t(h) * 4);
  stbi_image_free(pixels);
  return w > 0 && h > 0;
}

Rgb fromBytes(const unsigned char rgb[3]) { return {rgb[0] / 255.0f, rgb[1] / 255.0f, rgb[2] / 255.0f}; }

}  // namespace

void previewErrorColour(double texels, double redAt, unsigned char rgb[3]) {
  static const double green[3] = {20, 200, 40}, yellow[3] = {250, 220, 0}, red[3] = {230, 20, 20};
  double t = (std::isfinite(texels) && redAt > 0) ? std::clamp(texels / redAt, 0.0, 1.0) : 1.0;
  if (std::isnan(texels)) t = 1.0;
  t = std::round(t * 10) / 10;  // 11 steps: easier to read, and a smaller PNG
  for (int k = 0; k < 3; ++k) {
    const double v = t < 0.5 ? green[k] + (yellow[k] - green[k]) * (t / 0.5)
                             : yellow[k] + (red[k] - yellow[k]) * ((t - 0.5) / 0.5);
    rgb[k] = (unsigned char)std::lround(v);
  }
}

Status renderPreview(const LoadedScene& original, const std::vector<OutputPrimitive>& output,
                     const std::vector<std::vector<double>>& sampleErrors, const PreviewOptions& options,
                     PreviewImage& image) {
  image = PreviewImage{};
  if (!sampleErrors.empty()) {
    if (sampleErrors.size() != output.size())
      return Status::error(ErrorKind::InvalidInput, "preview: sample errors do not match the output primitives");
    for (size_t i = 0; i < output.size(); ++i)  // (none for a primitive without UVs, never drawn)
      if (sampleErrors[i].size() != output[i].indices.size() / 3 * 4 && !(sampleErrors[i].empty() && output[i].uvs.empty()))
        return Status::error(ErrorKind::InvalidInput, "preview: sample errors do not match the output primitives");
  }
  int material = options.material;
  if (material >= 0 && size_t(material) >= original.materials.size())
    return Status::error(ErrorKind::InvalidInput, "preview: material " + std::to_string(material) + " out of range");
  if (material < 0)
    for (const OutputPrimitive& p : output)
      if (p.material >= 0 && size_t(p.material) < original.materials.size() && p.uvs.size() == p.positions.size() &&
          !p.uvs.empty()) {
        material = p.material;
        break;
      }
  if (material < 0)
    return Status::error(ErrorKind::InvalidInput, "preview: no output primitive has texture coordinates and a material");
  const MaterialInfo& info = original.materials[size_t(material)];

  Texture tex;
  const bool decoded = decode(baseColourBytes(original, material), tex);
  double texW = decoded ? tex.w : (info.baseColorWidth > 0 ? info.baseColorWidth : 1024);
  double texH = decoded ? tex.h : (info.baseColorHeight > 0 ? info.baseColorHeight : 1024);
  const double scale = double(std::max(16, options.maxSize)) / std::max(texW, texH);
  const int W = std::max(1, int(std::lround(texW * scale))), H = std::max(1, int(std::lround(texH * scale)));
  Canvas canvas(W, H, options.antialias);

  // The texture, dimmed toward grey so the overlay reads.
  const Rgb grey{0.5f, 0.5f, 0.5f};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      Rgb c = decoded ? tex.sample((x + 0.5) / W * tex.w, (y + 0.5) / H * tex.h) : grey;
      float* p = canvas.at(x, y);
      p[0] = 0.55f * c.r + 0.45f * 0.35f;
      p[1] = 0.55f * c.g + 0.45f * 0.35f;
      p[2] = 0.55f * c.b + 0.45f * 0.35f;
    }

  // UV -> pixel, through KHR_texture_transform; a triangle is shifted by whole periods so its
  // centroid lies in [0,1)^2.
  auto transformUV = [&](const glm::vec2& uv) {
    glm::dvec2 t(uv);
    if (info.hasTextureTransform) t = glm::dvec2(info.textureTransform * glm::dvec3(t, 1.0));
    return t;
  };
  auto corners = [&](const glm::vec2& a, const glm::vec2& b, const glm::vec2& c, glm::dvec2 out[3]) {
    out[0] = transformUV(a);
    out[1] = transformUV(b);
    out[2] = transformUV(c);
    const glm::dvec2 centroid = (out[0] + out[1] + out[2]) / 3.0;
    const glm::dvec2 shift(info.repeatU ? std::floor(centroid.x) : 0.0, info.repeatV ? std::floor(centroid.y) : 0.0);
    for (int k = 0; k < 3; ++k) out[k] = glm::dvec2((out[k].x - shift.x) * W, (out[k].y - shift.y) * H);
  };

  // 1. Output triangles, filled by error.
  auto triangleColour = [&](size_t prim, size_t t) {
    if (sampleErrors.empty()) return Rgb{0.2f, 0.45f, 0.9f};
    double e = 0;
    for (int k = 0; k < 4; ++k) e = std::max(e, sampleErrors[prim][4 * t + size_t(k)]);
    if (std::isnan(e)) e = std::numeric_limits<double>::infinity();
    unsigned char rgb[3];
    previewErrorColour(e, options.redAt, rgb);
    return fromBytes(rgb);
  };
  auto drawn = [&](const OutputPrimitive& p) {
    return p.material == material && !p.uvs.empty() && p.uvs.size() == p.positions.size();
  };
  for (size_t pi = 0; pi < output.size(); ++pi) {
    const OutputPrimitive& p = output[pi];
    if (!drawn(p)) continue;
    for (size_t t = 0; t + 1 <= p.indices.size() / 3; ++t) {
      glm::dvec2 c[3];
      corners(p.uvs[p.indices[3 * t]], p.uvs[p.indices[3 * t + 1]], p.uvs[p.indices[3 * t + 2]], c);
      canvas.fillTriangle(c[0], c[1], c[2], triangleColour(pi, t), 0.45f);
      ++image.trianglesDrawn;
    }
  }

  // 2. The original's UV layout, faintly: each distinct UV edge once.
  if (options.drawOriginal)
    for (const MeshPrimitive& o : original.primitives) {
      if (o.material != material || o.uvs.size() != o.positions.size() || o.uvs.empty()) continue;
      std::map<std::pair<uint32_t, uint32_t>, bool> seen;
      for (size_t t = 0; t < o.indices.size() / 3; ++t) {
        glm::dvec2 c[3];
        corners(o.uvs[o.indices[3 * t]], o.uvs[o.indices[3 * t + 1]], o.uvs[o.indices[3 * t + 2]], c);
        for (int k = 0; k < 3; ++k) {
          uint32_t a = o.indices[3 * t + size_t(k)], b = o.indices[3 * t + size_t(k + 1) % 3];
          if (!seen.emplace(std::minmax(a, b), true).second) continue;
          canvas.line(c[k], c[(k + 1) % 3], Rgb{1, 1, 1}, 0.35f, 0.8);
        }
      }
    }

  // 3. Output triangle edges in their error colour, and the chart boundaries: UV edges (by UV
  // value, so duplicated vertices do not count) used by one triangle only.
  for (size_t pi = 0; pi < output.size(); ++pi) {
    const OutputPrimitive& p = output[pi];
    if (!drawn(p)) continue;
    // UVs equal to 1/8 texel count as the same point.
    auto key = [&](uint32_t v) {
      return std::make_pair(std::llround(double(p.uvs[v].x) * texW * 8), std::llround(double(p.uvs[v].y) * texH * 8));
    };
    using UvKey = std::pair<long long, long long>;
    std::map<std::pair<UvKey, UvKey>, int> edgeUse;
    for (size_t t = 0; t < p.indices.size() / 3; ++t)
      for (int k = 0; k < 3; ++k) {
        const UvKey a = key(p.indices[3 * t + size_t(k)]), b = key(p.indices[3 * t + size_t(k + 1) % 3]);
        ++edgeUse[std::minmax(a, b)];
      }
    std::vector<std::pair<glm::dvec2, glm::dvec2>> boundary;
    for (size_t t = 0; t < p.indices.size() / 3; ++t) {
      glm::dvec2 c[3];
      corners(p.uvs[p.indices[3 * t]], p.uvs[p.indices[3 * t + 1]], p.uvs[p.indices[3 * t + 2]], c);
      const Rgb colour = triangleColour(pi, t);
      for (int k = 0; k < 3; ++k) {
        const UvKey a = key(p.indices[3 * t + size_t(k)]), b = key(p.indices[3 * t + size_t(k + 1) % 3]);
        if (edgeUse[std::minmax(a, b)] == 1) boundary.emplace_back(c[k], c[(k + 1) % 3]);
        canvas.line(c[k], c[(k + 1) % 3], colour, 0.5f, 0.7);
      }
    }
    if (options.drawBoundaries)
      for (const auto& [a, b] : boundary) canvas.line(a, b, Rgb{0.05f, 0.05f, 0.12f}, 1.0f, 2.2);
  }

  // 4. Triangles at or over redAt ringed in red: they are often slivers too thin to see.
  if (!sampleErrors.empty())
    for (size_t pi = 0; pi < output.size(); ++pi) {
      const OutputPrimitive& p = output[pi];
      if (!drawn(p)) continue;
      for (size_t t = 0; t < p.indices.size() / 3; ++t) {
        double e = 0;
        for (int k = 0; k < 4; ++k) e = std::max(e, sampleErrors[pi][4 * t + size_t(k)]);
        if (!(e < options.redAt)) {
          glm::dvec2 c[3];
          corners(p.uvs[p.indices[3 * t]], p.uvs[p.indices[3 * t + 1]], p.uvs[p.indices[3 * t + 2]], c);
          const glm::dvec2 centre = (c[0] + c[1] + c[2]) / 3.0;
          double radius = 6.0;
          for (int k = 0; k < 3; ++k) radius = std::max(radius, glm::length(c[k] - centre) + 3.0);
          radius = std::min(radius, 40.0);
          constexpr int kSegments = 24;
          for (int k = 0; k < kSegments; ++k) {
            const double a0 = 2 * M_PI * k / kSegments, a1 = 2 * M_PI * (k + 1) / kSegments;
            canvas.line(centre + radius * glm::dvec2(std::cos(a0), std::sin(a0)),
                        centre + radius * glm::dvec2(std::cos(a1), std::sin(a1)), Rgb{0.9f, 0.05f, 0.05f}, 1.0f, 1.6);
          }
        }
      }
    }

  image.width = W;
  image.height = H;
  image.material = material;
  image.textureDecoded = decoded;
  canvas.toRgba(image.rgba);
  return Status::success();
}

Status encodePreviewPng(const PreviewImage& image, std::vector<unsigned char>& png) {
  png.clear();
  if (image.width <= 0 || image.height <= 0 || image.rgba.size() != size_t(image.width) * size_t(image.height) * 4)
    return Status::error(ErrorKind::OutputFailed, "preview: empty image");
  // RGB (the picture is opaque): smaller files.
  std::vector<unsigned char> rgb(size_t(image.width) * size_t(image.height) * 3);
  for (size_t i = 0, n = size_t(image.width) * size_t(image.height); i < n; ++i)
    std::memcpy(&rgb[3 * i], &image.rgba[4 * i], 3);
  stbi_write_png_compression_level = 9;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(context);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  if (!stbi_write_png_to_func(append, &png, image.width, image.height, 3, rgb.data(), image.width * 3))
    return Status::error(ErrorKind::OutputFailed, "preview: PNG encoding failed");
  return Status::success();
}

Status writePreviewPng(const std::string& path, const PreviewImage& image) {
  std::vector<unsigned char> png;
  if (Status s = encodePreviewPng(image, png); !s) return Status::error(s.kind, path + ": " + s.message);
  const std::string tmp = path + ".tmp-" + std::to_string(getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  bool ok = f != nullptr;
  if (ok) ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
  if (f != nullptr && std::fclose(f) != 0) ok = false;
  if (ok) ok = std::rename(tmp.c_str(), path.c_str()) == 0;
  if (!ok) {
    std::remove(tmp.c_str());
    return Status::error(ErrorKind::OutputFailed, path + ": cannot write the preview");
  }
  return Status::success();
}

}  // namespace uvp
