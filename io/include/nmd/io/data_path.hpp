// Where the motion data lives: the data folder (a --data option, else
// $NMD_DATA, else ../shared/data beside the checkout) and, inside it or in the
// checkout's git-ignored data/ folder (filled by tools/extract-data.sh), the
// folder of BVH files of one data set.
#pragma once

#include <string>
#include <vector>

namespace nmd::io {

// The data sets NMD knows by name, with their file-name label pattern.
enum class LabelPattern {
  BandaiNamco,  // dataset-N_{content}_{style}_{take}
  Xia,          // {style}_{contentIndex}_{take}
  File,         // a labels file (--labels labels.csv): any file names
};

struct DataSetName {
  std::string key;     // bandai2, bandai1, xia (the --set value)
  std::string folder;  // bandai-namco-2, bandai-namco-1, xia-test
  LabelPattern pattern;
};

const std::vector<DataSetName>& known_data_sets();
// The set of a labels file: key "labels", the folder given as it is.
DataSetName labels_data_set();
// Throws UsageError listing the known names.
const DataSetName& data_set_by_key(const std::string& key);

// `option` when not empty, else $NMD_DATA when set and not empty, else
// ../shared/data beside the source checkout.
std::string resolve_data_dir(const std::string& option);
// The checkout's git-ignored data/ folder (where the archives are extracted).
std::string repo_data_dir();

// The folder holding the set's .bvh files, searched in order:
//   dir itself when it holds .bvh files (an extracted folder given directly),
//   dir/<folder>/data, dir/<folder>, repo_data_dir()/<folder>/data.
// Throws IoError naming every place looked at, and telling to run
// tools/extract-data.sh when only the archive was found.
std::string find_set_dir(const std::string& dir, const DataSetName& set);

// The .bvh files of a folder (not recursive), sorted by name.
std::vector<std::string> list_bvh_files(const std::string& dir);

}  // namespace nmd::io
