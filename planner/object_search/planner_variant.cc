#include "planner/object_search/planner_variant.h"

namespace ferret::planner::object_search {

namespace {
constexpr bool RowsInEnumOrder() {
  for (std::size_t i = 0; i < kPlannerVariants.size(); ++i) {
    if (static_cast<std::size_t>(kPlannerVariants[i].kind) != i) return false;
  }
  return true;
}
static_assert(RowsInEnumOrder(), "kPlannerVariants[i].kind must be PlannerKind(i)");
}  // namespace

const PlannerVariant* FindPlannerVariant(std::string_view name) {
  for (const PlannerVariant& v : kPlannerVariants) {
    if (v.name == name) return &v;
  }
  return nullptr;
}

std::vector<std::string> PlannerVariantNameList() {
  std::vector<std::string> names;
  names.reserve(kPlannerVariants.size());
  for (const PlannerVariant& v : kPlannerVariants) names.emplace_back(v.name);
  return names;
}

std::string PlannerVariantNames(std::string_view separator) {
  std::string out;
  for (const PlannerVariant& v : kPlannerVariants) {
    if (!out.empty()) out += separator;
    out += v.name;
  }
  return out;
}

std::string_view ToString(PlannerKind kind) { return Variant(kind).name; }

bool ParsePlannerKind(std::string_view text, PlannerKind* out) {
  const PlannerVariant* v = FindPlannerVariant(text);
  if (v == nullptr) return false;
  *out = v->kind;
  return true;
}

}  // namespace ferret::planner::object_search
