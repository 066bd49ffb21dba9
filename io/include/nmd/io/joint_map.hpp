// The joint map: which joint of a skeleton plays each role that the model's
// clean-up and metrics need (the root, the hips, the spine chain, each leg's
// upper leg, lower leg, foot and toe), the up axis and the length unit. The
// one place joint roles are found: the foot lock's rig (rig.hpp), the
// grounding metrics (nmd/eval/grounding.hpp) and the checkpoint (the map's
// rows, joints.map in checkpoint_schema.hpp) all read it.
//
// Found automatically for the common naming schemes (Bandai-Namco Foot_L,
// Toes_L, UpperLeg_L; CMU/Xia LeftFoot, LeftToeBase, LeftUpLeg; Mixamo's
// mixamorig:LeftFoot, i.e. the CMU names behind a namespace prefix), otherwise
// read from a map file (--joints map.csv, columns role,joint).
//
// The length unit: unit_scale = (the skeleton's leg length) / kReferenceLegLength,
// the length units of this skeleton per centimetre of a Bandai-Namco
// performer, so thresholds and leashes set in centimetres on Bandai-Namco
// (core/foot_contacts.hpp, the foot lock) scale with the body: metres,
// inches and the CMU skeleton's units all work.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "nmd/io/skeleton.hpp"

namespace nmd::io {

// The Bandai-Namco leg, the body the thresholds in centimetres were set on:
// joint_map_unit_scale's mean of (|LowerLeg| + |Foot|) offsets over both legs
// on the skeleton every take of sets 1 and 2 shares (39.0811 + 40.9854 cm on
// the left), to the last digit, so that those skeletons come out at exactly
// 1 and the shipped models lock and score feet exactly as before.
inline constexpr double kReferenceLegLength = 80.06651036732862;

// Rows of a map: (role, joint name), the form of a map file and of the
// checkpoint. Roles: root, hips, spine (one row per joint, hips upward),
// left_upper_leg, left_lower_leg, left_foot, left_toe, the same with right_,
// and up (joint: x, y or z).
using JointMapRows = std::vector<std::pair<std::string, std::string>>;

// The lower leg (knee) is optional in the map (the metrics do not read it);
// the foot lock's rig needs it and says so.
struct LegJoints {
  int upper = -1, lower = -1, foot = -1, toe = -1;  // skeleton joint indices, hip to toe
};

struct JointMap {
  int root = -1;           // the hierarchy's root (joint 0 unless the map says otherwise)
  int hips = -1;           // the pelvis: the legs' common ancestor
  std::vector<int> spine;  // from the hips' child upward; spine[0] gives the pelvis' up direction
  std::array<LegJoints, 2> legs;  // left, right
  int up = 1;                     // 0 X, 1 Y, 2 Z
  double unit_scale = 1.0;        // length units per centimetre (see the top of the file)
  std::string scheme;             // "Bandai-Namco", "CMU", "Mixamo" or the map file's path
};

// The roles a map file may name, in the order rows are written.
const std::vector<std::string>& joint_map_roles();

// The map found by the naming schemes. Throws ValueError naming the roles
// missing under the closest scheme, the skeleton's joints, and --joints.
JointMap find_joint_map(const Skeleton& skeleton);

// The map of `rows` on `skeleton` (`source` names the rows in messages):
// roles not given are found as find_joint_map would (root: joint 0; hips: the
// upper legs' common ancestor; spine: the hips' children toward a head), the
// leg roles must be given (the lower legs may be left out). Throws
// ValueError naming an unknown role, a joint not in the skeleton (with the
// skeleton's joints) or a missing role.
JointMap resolve_joint_map(const JointMapRows& rows, const Skeleton& skeleton,
                           const std::string& source);

// rows empty: find_joint_map, else resolve_joint_map.
JointMap joint_map_for(const Skeleton& skeleton, const JointMapRows& rows,
                       const std::string& source = "joint map");

// A map file (columns role,joint; io/csv.hpp). Throws IoError "file:line: why"
// for a missing header, a short row, an unknown role or a repeated role.
JointMapRows read_joint_map_file(const std::string& path);

// The rows of a resolved map (every role, spine rows in order, up), so that
// the map travels by joint names to any skeleton of the same hierarchy.
JointMapRows joint_map_rows(const JointMap& map, const Skeleton& skeleton);
// Rows as CSV text with a header ("role,joint\n...") and back.
std::string format_joint_map_rows(const JointMapRows& rows);
JointMapRows parse_joint_map_rows(const std::string& text, const std::string& source);

// The mean over both legs of the offsets' lengths from the upper leg down to
// the foot, over kReferenceLegLength; 1 when a foot does not hang from its
// upper leg. Throws ValueError for a leg of zero length.
double joint_map_unit_scale(const JointMap& map, const Skeleton& skeleton);

}  // namespace nmd::io
