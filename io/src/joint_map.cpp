// The joint map (joint_map.hpp): the naming schemes, the map file and the
// rows that travel in a checkpoint.
#include "nmd/io/joint_map.hpp"

#include <algorithm>
#include <cctype>
#include <set>

#include "nmd/core/error.hpp"
#include "nmd/io/csv.hpp"

namespace nmd::io {
namespace {

// The leg roles in LegJoints order, left then right.
const std::array<const char*, 8> kLegRoles = {
    "left_upper_leg",  "left_lower_leg",  "left_foot",  "left_toe",
    "right_upper_leg", "right_lower_leg", "right_foot", "right_toe"};

struct Scheme {
  const char* name;
  std::array<const char*, 8> legs;  // kLegRoles order
};
// Mixamo's names are CMU's behind a namespace prefix ("mixamorig:LeftFoot"):
// names are compared without the prefix (base_name) and the scheme is called
// Mixamo when the matched joints carry one.
const std::array<Scheme, 2> kSchemes = {{
    {"Bandai-Namco",
     {"UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L", "UpperLeg_R", "LowerLeg_R", "Foot_R",
      "Toes_R"}},
    {"CMU",
     {"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
      "RightToeBase"}},
}};

// The name after the last ':' (a Maya/Mixamo namespace), else the name.
std::string base_name(const std::string& name) {
  const auto colon = name.rfind(':');
  return colon == std::string::npos ? name : name.substr(colon + 1);
}

int find_base(const Skeleton& s, const std::string& base) {
  for (int j = 0; j < s.num_joints(); ++j)
    if (base_name(s.joint(j).name) == base) return j;
  return -1;
}

bool is_ancestor(const Skeleton& s, int a, int j) {  // a strictly above j
  for (int p = s.joint(j).parent; p >= 0; p = s.joint(p).parent)
    if (p == a) return true;
  return false;
}

std::string joint_list(const Skeleton& s) {
  std::string out;
  for (const Joint& j : s.joints()) out += (out.empty() ? "" : ", ") + j.name;
  return out;
}

std::string hint(const Skeleton& s) {
  return cat("; the skeleton's joints: ", joint_list(s),
             "; give the roles in a map file (--joints map.csv, columns role,joint)");
}

LegJoints& leg_of(JointMap& m, std::size_t role) {
  return m.legs[role / 4];
}
int& leg_slot(JointMap& m, std::size_t role) {
  LegJoints& l = leg_of(m, role);
  switch (role % 4) {
    case 0:
      return l.upper;
    case 1:
      return l.lower;
    case 2:
      return l.foot;
    default:
      return l.toe;
  }
}
int leg_value(const JointMap& m, std::size_t role) {
  const LegJoints& l = m.legs[role / 4];
  const int v[4] = {l.upper, l.lower, l.foot, l.toe};
  return v[role % 4];
}

// The joints from `from` (excluded) down to `to` (included), top first.
std::vector<int> path_down(const Skeleton& s, int from, int to) {
  std::vector<int> out;
  for (int j = to; j >= 0 && j != from; j = s.joint(j).parent) out.push_back(j);
  std::reverse(out.begin(), out.end());
  return out;
}

// The spine below the hips: the path to a joint named Head when there is one
// outside the legs, else the hips' first child that is not on a leg.
std::vector<int> find_spine(const Skeleton& s, const JointMap& m) {
  auto on_leg = [&](int j) {
    for (const LegJoints& l : m.legs)
      if (j == l.upper || is_ancestor(s, j, l.upper)) return true;
    return false;
  };
  const int head = find_base(s, "Head");
  if (head >= 0 && is_ancestor(s, m.hips, head)) {
    std::vector<int> p = path_down(s, m.hips, head);
    if (!p.empty() && !on_leg(p.front())) return p;
  }
  for (int c : s.children(m.hips))
    if (!on_leg(c)) return {c};
  return {};
}

// Fills what the rows did not give, checks the legs, derives the unit.
void complete(JointMap& m, const Skeleton& s, const std::string& source) {
  // A leg whose foot hangs from its upper leg is a chain: the lower leg (when
  // given) between them, the toe below the foot. (A foot that does not hang
  // from its leg, in synthetic skeletons whose feet are placed directly,
  // serves the metrics; the foot lock's rig refuses it, RigT::check.)
  for (std::size_t side = 0; side < 2; ++side) {
    const LegJoints& l = m.legs[side];
    if (!is_ancestor(s, l.upper, l.foot)) continue;
    const std::size_t r0 = 4 * side;
    auto below = [&](int j, int a, std::size_t rj, std::size_t ra) {
      if (!is_ancestor(s, a, j))
        throw ValueError(cat("joint map (", source, "): ", kLegRoles[rj], " '", s.joint(j).name,
                             "' is not below ", kLegRoles[ra], " '", s.joint(a).name, "'"));
    };
    if (l.lower >= 0) {
      below(l.lower, l.upper, r0 + 1, r0);
      below(l.foot, l.lower, r0 + 2, r0 + 1);
    }
    below(l.toe, l.foot, r0 + 3, r0 + 2);
  }
  if (m.legs[0].upper == m.legs[1].upper)
    throw ValueError(cat("joint map (", source, "): the left and right legs are the same joints"));
  if (m.root < 0) m.root = 0;
  if (m.hips < 0) {  // the upper legs' lowest common ancestor
    for (int p = s.joint(m.legs[0].upper).parent; p >= 0 && m.hips < 0; p = s.joint(p).parent)
      if (is_ancestor(s, p, m.legs[1].upper)) m.hips = p;
    if (m.hips < 0)
      throw ValueError(cat("joint map (", source, "): the upper legs '",
                           s.joint(m.legs[0].upper).name, "' and '", s.joint(m.legs[1].upper).name,
                           "' have no common ancestor to be the hips"));
  }
  if (m.spine.empty()) m.spine = find_spine(s, m);
  if (m.spine.empty())
    throw ValueError(cat("joint map (", source, "): no spine joint below the hips '",
                         s.joint(m.hips).name, "' outside the legs", hint(s)));
  m.unit_scale = joint_map_unit_scale(m, s);
}

int parse_axis(const std::string& v) {
  if (v.size() == 1) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(v[0])));
    if (c == 'x' || c == 'y' || c == 'z') return c - 'x';
  }
  return -1;
}

}  // namespace

const std::vector<std::string>& joint_map_roles() {
  static const std::vector<std::string> roles = [] {
    std::vector<std::string> r = {"root", "hips", "spine"};
    r.insert(r.end(), kLegRoles.begin(), kLegRoles.end());
    r.push_back("up");
    return r;
  }();
  return roles;
}

JointMap find_joint_map(const Skeleton& s) {
  std::size_t best_found = 0;
  std::string best_missing;
  const Scheme* best = &kSchemes[0];
  for (const Scheme& scheme : kSchemes) {
    JointMap m;
    std::size_t found = 0;
    std::string missing;
    bool prefixed = false;
    for (std::size_t r = 0; r < kLegRoles.size(); ++r) {
      const int j = find_base(s, scheme.legs[r]);
      leg_slot(m, r) = j;
      if (j < 0 && r % 4 == 1) continue;  // the lower leg is optional (joint_map.hpp)
      if (j >= 0) {
        ++found;
        prefixed = prefixed || s.joint(j).name.find(':') != std::string::npos;
      } else {
        missing += cat(missing.empty() ? "" : ", ", kLegRoles[r], " (", scheme.legs[r], ")");
      }
    }
    std::size_t needed = kLegRoles.size();
    for (const LegJoints& l : m.legs) needed -= l.lower < 0 ? 1 : 0;
    if (found == needed) {
      const bool mixamo = prefixed && base_name(s.joint(m.legs[0].foot).name) == "LeftFoot" &&
                          s.joint(m.legs[0].foot).name.find("mixamo") != std::string::npos;
      m.scheme = mixamo ? "Mixamo" : scheme.name;
      complete(m, s, m.scheme + " names");
      return m;
    }
    if (found > best_found) best_found = found, best_missing = missing, best = &scheme;
  }
  if (best_found == 0)
    throw ValueError(
        cat("joint map: the joint names follow no known scheme (Bandai-Namco Foot_L, "
            "CMU/Xia LeftFoot, Mixamo mixamorig:LeftFoot)",
            hint(s)));
  throw ValueError(
      cat("joint map: the ", best->name, " names are incomplete, missing ", best_missing, hint(s)));
}

JointMap resolve_joint_map(const JointMapRows& rows, const Skeleton& s, const std::string& source) {
  JointMap m;
  m.scheme = source;
  std::set<std::string> seen;
  for (const auto& [role, name] : rows) {
    const auto& roles = joint_map_roles();
    if (std::find(roles.begin(), roles.end(), role) == roles.end()) {
      std::string known;
      for (const std::string& r : roles) known += (known.empty() ? "" : ", ") + r;
      throw ValueError(
          cat("joint map (", source, "): unknown role '", role, "' (roles: ", known, ")"));
    }
    if (role != "spine" && !seen.insert(role).second)
      throw ValueError(cat("joint map (", source, "): the role '", role, "' is given twice"));
    if (role == "up") {
      m.up = parse_axis(name);
      if (m.up < 0)
        throw ValueError(cat("joint map (", source, "): up is '", name, "', expected x, y or z"));
      continue;
    }
    const int j = s.find(name);
    if (j < 0)
      throw ValueError(cat("joint map (", source, "): ", role, " '", name,
                           "' is not a joint of the skeleton", hint(s)));
    if (role == "root")
      m.root = j;
    else if (role == "hips")
      m.hips = j;
    else if (role == "spine")
      m.spine.push_back(j);
    else
      for (std::size_t r = 0; r < kLegRoles.size(); ++r)
        if (role == kLegRoles[r]) leg_slot(m, r) = j;
  }
  std::string missing;
  for (std::size_t r = 0; r < kLegRoles.size(); ++r)
    if (leg_value(m, r) < 0 && r % 4 != 1)
      missing += cat(missing.empty() ? "" : ", ", kLegRoles[r]);
  if (!missing.empty())
    throw ValueError(cat("joint map (", source, "): no joint for the roles ", missing, hint(s)));
  complete(m, s, source);
  return m;
}

JointMap joint_map_for(const Skeleton& skeleton, const JointMapRows& rows,
                       const std::string& source) {
  return rows.empty() ? find_joint_map(skeleton) : resolve_joint_map(rows, skeleton, source);
}

namespace {

JointMapRows rows_of(const CsvTable& t) {
  const int ri = t.column("role"), ji = t.column("joint");
  if (ri < 0 || ji < 0)
    throw IoError(t.header_line == 0
                      ? cat(t.path, ": no rows (expected the columns role,joint)")
                      : t.where(t.header_line) + "expected a header with the columns role,joint");
  const auto& roles = joint_map_roles();
  JointMapRows rows;
  std::set<std::string> seen;
  for (const CsvRow& row : t.rows) {
    const int need = std::max(ri, ji);
    if (static_cast<int>(row.cells.size()) <= need)
      throw IoError(
          cat(t.where(row.line), "expected ", need + 1, " columns, got ", row.cells.size()));
    const std::string& role = row.cells[static_cast<std::size_t>(ri)];
    const std::string& joint = row.cells[static_cast<std::size_t>(ji)];
    if (std::find(roles.begin(), roles.end(), role) == roles.end()) {
      std::string known;
      for (const std::string& r : roles) known += (known.empty() ? "" : ", ") + r;
      throw IoError(cat(t.where(row.line), "unknown role '", role, "' (roles: ", known, ")"));
    }
    if (role != "spine" && !seen.insert(role).second)
      throw IoError(cat(t.where(row.line), "the role '", role, "' is given twice"));
    if (joint.empty()) throw IoError(cat(t.where(row.line), "no joint for the role '", role, "'"));
    rows.emplace_back(role, joint);
  }
  return rows;
}

}  // namespace

JointMapRows read_joint_map_file(const std::string& path) {
  return rows_of(read_csv(path));
}

JointMapRows parse_joint_map_rows(const std::string& text, const std::string& source) {
  return rows_of(parse_csv(text, source));
}

JointMapRows joint_map_rows(const JointMap& m, const Skeleton& s) {
  JointMapRows rows;
  rows.emplace_back("root", s.joint(m.root).name);
  rows.emplace_back("hips", s.joint(m.hips).name);
  for (int j : m.spine) rows.emplace_back("spine", s.joint(j).name);
  for (std::size_t r = 0; r < kLegRoles.size(); ++r)
    if (leg_value(m, r) >= 0) rows.emplace_back(kLegRoles[r], s.joint(leg_value(m, r)).name);
  rows.emplace_back("up", std::string(1, static_cast<char>('x' + m.up)));
  return rows;
}

std::string format_joint_map_rows(const JointMapRows& rows) {
  std::string out = "role,joint\n";
  for (const auto& [role, joint] : rows) out += role + "," + joint + "\n";
  return out;
}

double joint_map_unit_scale(const JointMap& m, const Skeleton& s) {
  double sum = 0;
  for (const LegJoints& l : m.legs) {
    // A foot that does not hang from its leg (a synthetic skeleton whose feet
    // are placed directly) gives no leg length: centimetres are assumed.
    if (!is_ancestor(s, l.upper, l.foot)) return 1.0;
    for (int j : path_down(s, l.upper, l.foot)) sum += s.joint(j).offset.norm();
  }
  const double leg = sum / 2;
  if (!(leg > 0))
    throw ValueError(cat("joint map: the legs have no length (upper leg '",
                         s.joint(m.legs[0].upper).name, "' to foot '", s.joint(m.legs[0].foot).name,
                         "' offsets are zero)"));
  return leg / kReferenceLegLength;
}

}  // namespace nmd::io
