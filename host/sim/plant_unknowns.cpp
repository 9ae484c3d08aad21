#include "host/sim/plant_unknowns.hpp"

#include <algorithm>
#include <stdexcept>

namespace coweld::sim {

const std::vector<PlantUnknown>& all_plant_unknowns() {
  static const std::vector<PlantUnknown> all{PlantUnknown::kSensorNoise,  PlantUnknown::kSensorBias,
                                             PlantUnknown::kBaseOffset,   PlantUnknown::kBaseRotation,
                                             PlantUnknown::kDisturbance,   PlantUnknown::kQuantisation};
  return all;
}

const char* to_string(PlantUnknown u) noexcept {
  switch (u) {
    case PlantUnknown::kSensorNoise: return "noise";
    case PlantUnknown::kSensorBias: return "bias";
    case PlantUnknown::kBaseOffset: return "base-offset";
    case PlantUnknown::kBaseRotation: return "base-rotation";
    case PlantUnknown::kDisturbance: return "disturbance";
    case PlantUnknown::kQuantisation: return "quantisation";
  }
  return "?";
}

PlantUnknown parse_plant_unknown(std::string_view name) {
  for (const PlantUnknown u : all_plant_unknowns())
    if (name == to_string(u)) return u;
  std::string known;
  for (const PlantUnknown u : all_plant_unknowns()) known += std::string(known.empty() ? "" : ", ") + to_string(u);
  throw std::invalid_argument("unknown plant unknown '" + std::string(name) + "' (expected " + known + " or all)");
}

std::vector<PlantUnknown> parse_plant_unknowns(std::string_view list) {
  std::vector<PlantUnknown> out;
  std::size_t pos = 0;
  while (pos <= list.size()) {
    const std::size_t comma = std::min(list.find(',', pos), list.size());
    const std::string_view item = list.substr(pos, comma - pos);
    if (item.empty()) throw std::invalid_argument("empty item in '" + std::string(list) + "'");
    if (item == "all") {
      out = all_plant_unknowns();
    } else {
      const PlantUnknown u = parse_plant_unknown(item);
      if (std::find(out.begin(), out.end(), u) == out.end()) out.push_back(u);
    }
    pos = comma + 1;
  }
  return out;
}

std::string describe(const std::vector<PlantUnknown>& unknowns) {
  if (unknowns.empty()) return "nothing";
  std::string s;
  for (const PlantUnknown u : unknowns) s += std::string(s.empty() ? "" : "+") + to_string(u);
  return s;
}

CellModel without_unknowns(CellModel cell, const std::vector<PlantUnknown>& unknowns) {
  SimSettings& sim = cell.sim;
  for (const PlantUnknown u : unknowns) {
    switch (u) {
      case PlantUnknown::kSensorNoise: sim.ft.noise.setZero(); break;
      case PlantUnknown::kSensorBias: sim.ft.bias.setZero(); break;
      case PlantUnknown::kBaseOffset:
        for (BaseError& e : sim.base_errors) e.error.translation().setZero();
        break;
      case PlantUnknown::kBaseRotation:
        for (BaseError& e : sim.base_errors) e.error.linear().setIdentity();
        break;
      case PlantUnknown::kDisturbance: sim.disturbance = Disturbance{}; break;
      case PlantUnknown::kQuantisation: sim.encoder_resolution = 0.0; break;
    }
  }
  return cell;
}

}  // namespace coweld::sim
