// A glTF model assembled in memory by the project's own generators (the bundled sample in
// assets/ and the benchmark's surfaces in bench/): one buffer, views aligned to 4 bytes, float
// attributes with optional min/max, 16- or 32-bit indices. Header-only; the target that
// includes it links tinygltf (through the uvpreserve library). The tests build their glTF by
// hand instead: they need malformed files this builder is not meant to make.
#pragma once

#include <tiny_gltf.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace uvp_support {

struct GlbBuilder {
  tinygltf::Model model;

  explicit GlbBuilder(const std::string& generator) {
    model.asset.version = "2.0";
    model.asset.generator = generator;
    model.buffers.emplace_back();
  }

  std::vector<unsigned char>& bin() { return model.buffers[0].data; }

  // Appends bytes as a new buffer view (4-byte aligned, as accessors of floats need).
  int addView(const void* data, size_t bytes, int target) {
    while (bin().size() % 4) bin().push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = bin().size();
    v.byteLength = bytes;
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    bin().insert(bin().end(), p, p + bytes);
    model.bufferViews.push_back(v);
    return int(model.bufferViews.size() - 1);
  }

  // count elements of comps floats each; minMax: write the bounds (POSITION requires them).
  int addFloats(const float* data, size_t count, int type, int comps, bool minMax) {
    tinygltf::Accessor a;
    a.bufferView = addView(data, count * size_t(comps) * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.type = type;
    a.count = count;
    if (minMax) {
      a.minValues.assign(size_t(comps), 1e300);
      a.maxValues.assign(size_t(comps), -1e300);
      for (size_t i = 0; i < count * size_t(comps); ++i) {
        a.minValues[i % size_t(comps)] = std::min(a.minValues[i % size_t(comps)], double(data[i]));
        a.maxValues[i % size_t(comps)] = std::max(a.maxValues[i % size_t(comps)], double(data[i]));
      }
    }
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }
  int addFloats(const std::vector<float>& data, int type, int comps, bool minMax) {
    return addFloats(data.data(), data.size() / size_t(comps), type, comps, minMax);
  }

  // wide: 32-bit indices; otherwise 16-bit (the caller knows every index fits).
  int addIndices(const std::vector<uint32_t>& idx, bool wide) {
    tinygltf::Accessor a;
    if (wide) {
      a.bufferView = addView(idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    } else {
      const std::vector<uint16_t> narrow(idx.begin(), idx.end());
      a.bufferView = addView(narrow.data(), narrow.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    }
    a.type = TINYGLTF_TYPE_SCALAR;
    a.count = idx.size();
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }

  // An embedded PNG as the base colour texture of `material` (its other fields as given);
  // returns the material's index.
  int addBaseColorMaterial(const std::vector<unsigned char>& png, const std::string& imageName,
                           const tinygltf::Sampler& sampler, tinygltf::Material material) {
    tinygltf::Image image;
    image.name = imageName;
    image.mimeType = "image/png";
    image.bufferView = addView(png.data(), png.size(), 0);
    model.images.push_back(image);
    model.samplers.push_back(sampler);
    tinygltf::Texture tex;
    tex.sampler = int(model.samplers.size() - 1);
    tex.source = int(model.images.size() - 1);
    model.textures.push_back(tex);
    material.pbrMetallicRoughness.baseColorTexture.index = int(model.textures.size() - 1);
    model.materials.push_back(material);
    return int(model.materials.size() - 1);
  }
};

}  // namespace uvp_support
