// The parsed glTF document behind uvp::Document. Only src/gltf_*.cpp include this.
#pragma once
#include <tiny_gltf.h>

#include <string>

#include "uvpreserve/gltf.h"

namespace uvp {

struct Document {
  tinygltf::Model model;  // images hold their original encoded bytes (as_is == true, mimeType set)
  std::string path;       // the file it was read from ("" for memory)
  std::string baseDir;    // folder external URIs resolve against
};

namespace detail {
// KHR_texture_transform's object as the 3x3 matrix it applies to UVs (T * R * S; missing members
// at their defaults).
glm::dmat3 textureTransformMatrix(const tinygltf::Value& ext);
}  // namespace detail

}  // namespace uvp
