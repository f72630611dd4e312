#include "hdmnet/model/options.h"

#include <nlohmann/json.hpp>

#include "hdmnet/core/error.h"

namespace hdmnet::model {

HDMNetOptions HDMNetOptions::paper() {
  HDMNetOptions o;
  o.num_points = 16384;
  o.layers[0] = {1024, 64, {32, 32, 64}, {32, 64}};
  o.layers[1] = {512, 32, {64, 64, 128}, {64, 128}};
  o.layers[2] = {256, 16, {128, 128, 256}, {128, 256}};
  return o;
}

HDMNetOptions HDMNetOptions::small() {
  HDMNetOptions o;
  o.num_points = 4096;
  o.layers[0] = {512, 32, {16, 16, 32}, {16, 32}};
  o.layers[1] = {256, 16, {32, 32, 64}, {32, 64}};
  o.layers[2] = {128, 16, {64, 64, 128}, {64, 128}};
  o.coarse_width = 128;
  return o;
}

HDMNetOptions HDMNetOptions::preset(const std::string& name) {
  if (name == "paper") return paper();
  if (name == "small") return small();
  throw Error("unknown model preset '" + name + "' (expected paper or small)");
}

void HDMNetOptions::validate() const {
  auto fail = [](const std::string& what) { throw Error("invalid HDMNet options: " + what); };
  if (num_points <= 0) fail("num_points must be positive");
  int input = num_points;
  for (int l = 0; l < 3; ++l) {
    const auto& L = layers[static_cast<std::size_t>(l)];
    const std::string name = "layers[" + std::to_string(l) + "]";
    if (L.num_keypoints <= 0 || L.num_keypoints > input)
      fail(name + ".num_keypoints = " + std::to_string(L.num_keypoints) + " must be in 1.." + std::to_string(input));
    if (L.k <= 0 || L.k > input) fail(name + ".k = " + std::to_string(L.k) + " must be in 1.." + std::to_string(input));
    if (L.grouping_mlp.empty() || L.descriptor_mlp.empty()) fail(name + " needs grouping and descriptor widths");
    for (int w : L.grouping_mlp)
      if (w <= 0) fail(name + ".grouping_mlp has a non-positive width");
    for (int w : L.descriptor_mlp)
      if (w <= 0) fail(name + ".descriptor_mlp has a non-positive width");
    input = L.num_keypoints;
  }
  const int m3 = layers[2].num_keypoints;
  if (coarse_k1 <= 0 || coarse_k1 > m3) fail("coarse_k1 must be in 1.." + std::to_string(m3));
  if (coarse_k2 <= 0 || coarse_k2 > m3) fail("coarse_k2 must be in 1.." + std::to_string(m3));
  if (fine_k <= 0 || fine_k > layers[1].num_keypoints) fail("fine_k exceeds the layer-2 keypoints");
  if (interpolation_k <= 0 || interpolation_k > m3) fail("interpolation_k must be in 1.." + std::to_string(m3));
  if (coarse_width <= 0 || mask_hidden <= 0) fail("widths must be positive");
  if (neighborhood_k <= 0 || neighborhood_k > m3) fail("neighborhood_k must be in 1.." + std::to_string(m3));
}

std::string HDMNetOptions::variant() const {
  std::vector<std::string> parts;
  if (hregnet_mode) {
    parts.push_back("HRegNet coarse layer");
  } else {
    if (!double_matching) parts.push_back("w/o DM");
    if (!sparse_to_denser) parts.push_back("w/o STD");
    if (!feature_similarity) parts.push_back("w/o f_s");
  }
  if (!mask) parts.push_back("w/o mask");
  std::string text;
  for (const auto& p : parts) text += (text.empty() ? "" : ", ") + p;
  return text;
}

nlohmann::json HDMNetOptions::to_json() const {
  nlohmann::json layers_j = nlohmann::json::array();
  for (const auto& L : layers)
    layers_j.push_back({{"num_keypoints", L.num_keypoints},
                        {"k", L.k},
                        {"grouping_mlp", L.grouping_mlp},
                        {"descriptor_mlp", L.descriptor_mlp}});
  return {{"num_points", num_points},
          {"voxel_size_m", voxel_size_m},
          {"layers", layers_j},
          {"coarse_k1", coarse_k1},
          {"coarse_k2", coarse_k2},
          {"coarse_width", coarse_width},
          {"fine_k", fine_k},
          {"mask_hidden", mask_hidden},
          {"interpolation_k", interpolation_k},
          {"double_matching", double_matching},
          {"sparse_to_denser", sparse_to_denser},
          {"feature_similarity", feature_similarity},
          {"mask", mask},
          {"hregnet_mode", hregnet_mode},
          {"neighborhood_k", neighborhood_k}};
}

HDMNetOptions HDMNetOptions::from_json(const nlohmann::json& j) {
  HDMNetOptions o;
  try {
    o.num_points = j.at("num_points");
    o.voxel_size_m = j.at("voxel_size_m");
    for (std::size_t l = 0; l < 3; ++l) {
      const auto& L = j.at("layers").at(l);
      o.layers[l] = {L.at("num_keypoints"), L.at("k"), L.at("grouping_mlp").get<std::vector<int>>(),
                     L.at("descriptor_mlp").get<std::vector<int>>()};
    }
    o.coarse_k1 = j.at("coarse_k1");
    o.coarse_k2 = j.at("coarse_k2");
    o.coarse_width = j.at("coarse_width");
    o.fine_k = j.at("fine_k");
    o.mask_hidden = j.at("mask_hidden");
    o.interpolation_k = j.at("interpolation_k");
    o.double_matching = j.at("double_matching");
    o.sparse_to_denser = j.at("sparse_to_denser");
    o.feature_similarity = j.at("feature_similarity");
    o.mask = j.at("mask");
    o.hregnet_mode = j.at("hregnet_mode");
    o.neighborhood_k = j.at("neighborhood_k");
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("HDMNet options: ") + e.what());
  }
  o.validate();
  return o;
}

std::vector<std::string> HDMNetOptions::differences(const HDMNetOptions& other) const {
  // Compare through JSON so that every field (and any added later) is covered.
  std::vector<std::string> out;
  const nlohmann::json a = to_json(), b = other.to_json();
  const nlohmann::json patch = nlohmann::json::diff(a, b);
  for (const auto& op : patch) {
    const std::string path = op.at("path");
    const nlohmann::json::json_pointer ptr(path);
    const std::string mine = a.contains(ptr) ? a.at(ptr).dump() : "(absent)";
    const std::string theirs = b.contains(ptr) ? b.at(ptr).dump() : "(absent)";
    out.push_back(path.substr(1) + ": " + mine + " vs " + theirs);
  }
  return out;
}

}  // namespace hdmnet::model
