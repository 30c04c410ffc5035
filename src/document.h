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

}  // namespace uvp
