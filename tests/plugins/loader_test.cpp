// The loader's errors, one kind per failure, each naming the file, from deliberately broken fixture plugins
// (tests/plugins/fixtures) and files made here.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_host.hpp"
#include "test_host.hpp"

#ifndef R2R_TEST_FIXTURE_DIR
#error "R2R_TEST_FIXTURE_DIR must name the fixture directory"
#endif

namespace fs = std::filesystem;

namespace r2r {
namespace {

const fs::path kBroken = fs::path(R2R_TEST_FIXTURE_DIR) / "broken";
const fs::path kDuplicate = fs::path(R2R_TEST_FIXTURE_DIR) / "duplicate";

fs::path fixture(const std::string& id) { return kBroken / plugin_file_name(id); }

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// A private scratch directory, removed at the end.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "r2r_loader_XXXXXX").string();
    path = mkdtemp(tmpl.data());
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(Loader, FileNameRule) { EXPECT_EQ(plugin_file_name("nelder_mead"), "r2r_strategy_nelder_mead.so"); }

TEST(Loader, MissingFile) {
  const PluginLoad l = load_strategy_plugin(kBroken / "r2r_strategy_does_not_exist.so");
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::file_not_found);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_does_not_exist.so")) << l.error.message;
}

TEST(Loader, NotASharedObject) {
  TempDir dir;
  const fs::path f = dir.path / "r2r_strategy_garbage.so";
  std::ofstream(f) << "this is not an ELF file\n";
  const PluginLoad l = load_strategy_plugin(f);
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::dlopen_failed);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_garbage.so")) << l.error.message;
}

TEST(Loader, MissingEntryPoint) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_no_entry"));
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::missing_entry_point);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_no_entry.so")) << l.error.message;
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_plugin_init")) << l.error.message;
}

TEST(Loader, AbiMajorMismatchSaysExpectedAndFound) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_wrong_abi"));
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::abi_mismatch);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_wrong_abi.so")) << l.error.message;
  EXPECT_TRUE(contains(l.error.message, "major 99, expected 1")) << l.error.message;
}

TEST(Loader, TableTooSmallSaysExpectedAndFound) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_small_table"));
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::table_too_small);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_small_table.so")) << l.error.message;
  EXPECT_TRUE(contains(l.error.message, "16 bytes, expected at least " + std::to_string(sizeof(r2r_strategy_api))))
      << l.error.message;
}

TEST(Loader, NullTable) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_null_table"));
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::init_returned_null);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_null_table.so")) << l.error.message;
}

TEST(Loader, InvalidId) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_bad_id"));
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::invalid_table);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_bad_id.so")) << l.error.message;
  EXPECT_TRUE(contains(l.error.message, "'Bad-Id'")) << l.error.message;
}

TEST(Loader, ThrowingCreateIsReportedWithThePluginsMessage) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_throwing_create"));
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->id, "fixture_throwing_create");
  EXPECT_EQ(l.plugin->version, "0.0.1");
  EXPECT_EQ(l.plugin->abi_major, R2R_STRATEGY_ABI_MAJOR);
  const StrategyCreate c = StrategyInstance::create(*l.plugin, test::make_problem());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error.kind, PluginErrorKind::create_failed);
  EXPECT_EQ(c.error.plugin_code, R2R_ERR_INTERNAL);
  EXPECT_TRUE(contains(c.error.message, "fixture_throwing_create always throws")) << c.error.message;
  EXPECT_TRUE(contains(c.error.message, "r2r_strategy_fixture_throwing_create.so")) << c.error.message;
}

TEST(Loader, InconsistentProblemIsRefusedBeforeThePluginSeesIt) {
  const PluginLoad l = load_strategy_plugin(fixture("fixture_throwing_create"));
  ASSERT_TRUE(l.ok());
  StrategyProblem p = test::make_problem();
  p.adapted = {1, 7, 7};
  const StrategyCreate c = StrategyInstance::create(*l.plugin, p);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error.kind, PluginErrorKind::invalid_problem);
  EXPECT_TRUE(contains(c.error.message, "θ7")) << c.error.message;
}

TEST(Loader, DuplicateIdNamesBothFiles) {
  const PluginLoad l = find_strategy("fixture_dup", {kDuplicate});
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::duplicate_id);
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_dup_a.so")) << l.error.message;
  EXPECT_TRUE(contains(l.error.message, "r2r_strategy_fixture_dup_b.so")) << l.error.message;

  const PluginScan scan = scan_strategy_plugins({kDuplicate});
  ASSERT_EQ(scan.plugins.size(), 1u);
  ASSERT_EQ(scan.errors.size(), 1u);
  EXPECT_EQ(scan.errors[0].kind, PluginErrorKind::duplicate_id);
}

TEST(Loader, SameFileThroughTwoDirectoriesIsNoDuplicate) {
  const PluginLoad l = find_strategy("fixture_throwing_create", {kBroken, kBroken / "." , kBroken / "../broken"});
  EXPECT_TRUE(l.ok()) << l.error.message;
}

TEST(Loader, BrokenFilesDoNotHideAGoodOne) {
  const PluginLoad l = find_strategy("fixture_throwing_create", {kBroken});
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->file.filename(), "r2r_strategy_fixture_throwing_create.so");
}

TEST(Loader, UnknownIdListsWhatWasFoundAndWhere) {
  const fs::path missing = kBroken / "no_such_dir";
  const PluginLoad l = find_strategy("no_such_strategy", {kBroken, kDuplicate, missing});
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::unknown_id);
  const std::string& m = l.error.message;
  EXPECT_TRUE(contains(m, "'no_such_strategy'")) << m;
  EXPECT_TRUE(contains(m, "fixture_throwing_create (")) << m;
  EXPECT_TRUE(contains(m, "fixture_dup (")) << m;
  EXPECT_TRUE(contains(m, kBroken.string())) << m;
  EXPECT_TRUE(contains(m, missing.string() + " (missing)")) << m;
  EXPECT_TRUE(contains(m, "[abi_mismatch]")) << m;  // the broken files are listed with why
  EXPECT_TRUE(contains(m, "R2R_PLUGIN_PATH")) << m;
}

TEST(Loader, ScanCollectsEveryFailure) {
  const PluginScan scan = scan_strategy_plugins({kBroken});
  ASSERT_EQ(scan.plugins.size(), 1u);  // fixture_throwing_create loads; it only fails at create
  EXPECT_EQ(scan.errors.size(), 5u);
}

TEST(Loader, FindsTheFirstPartyPluginsByDefault) {
  // The tests run from build/tests: the default directories include build/lib/r2r/plugins.
  ASSERT_EQ(unsetenv("R2R_PLUGIN_PATH"), 0);
  for (const char* id : {"nelder_mead", "r2r_dm", "nlopt"}) {
    const PluginLoad l = find_strategy(id);
    ASSERT_TRUE(l.ok()) << l.error.message;
    EXPECT_EQ(l.plugin->file.filename(), plugin_file_name(id));
  }
}

TEST(Loader, PluginPathEnvironmentIsSearchedFirst) {
  ASSERT_EQ(setenv("R2R_PLUGIN_PATH", (kDuplicate.string() + "::" + kBroken.string()).c_str(), 1), 0);
  const std::vector<fs::path> dirs = default_plugin_dirs();
  ASSERT_GE(dirs.size(), 3u);
  EXPECT_EQ(dirs[0], kDuplicate);
  EXPECT_EQ(dirs[1], kBroken);
  const PluginLoad l = find_strategy("fixture_throwing_create");
  EXPECT_TRUE(l.ok()) << l.error.message;
  ASSERT_EQ(unsetenv("R2R_PLUGIN_PATH"), 0);
}

// The search order (docs/plugin-guide.md, "Where plugins are found"): R2R_PLUGIN_PATH, the administrator's
// directory for an installed executable, the installed tree's directory, the build tree's.
TEST(Loader, SearchOrderOfAnInstalledExecutable) {
  const TempDir t;
  const fs::path exe = t.path / "usr/bin/r2r-sim";  // no CMakeCache.txt in t.path/usr: an installed tree
  const std::vector<fs::path> dirs = plugin_search_dirs("/p1:/p2", exe, "/usr/local/lib/r2r/plugins");
  ASSERT_GE(dirs.size(), 4u);
  EXPECT_EQ(dirs[0], "/p1");
  EXPECT_EQ(dirs[1], "/p2");
  EXPECT_EQ(dirs[2], "/usr/local/lib/r2r/plugins");
  EXPECT_EQ(dirs.back(), t.path / "usr/lib/r2r/plugins");
  for (std::size_t k = 3; k < dirs.size(); ++k) EXPECT_EQ(dirs[k].parent_path().filename(), "r2r") << dirs[k];
  // A directory named twice is searched once, where it first comes.
  const std::vector<fs::path> again = plugin_search_dirs("/usr/local/lib/r2r/plugins", exe, "/usr/local/lib/r2r/plugins");
  EXPECT_EQ(again.size(), dirs.size() - 2);
  EXPECT_EQ(again[0], "/usr/local/lib/r2r/plugins");
  // No administrator's directory configured: none searched.
  EXPECT_EQ(plugin_search_dirs(nullptr, exe, "").size(), dirs.size() - 3);
}

TEST(Loader, BuildTreeExecutablesSkipTheAdministratorsDirectory) {
  const TempDir t;
  std::ofstream(t.path / "CMakeCache.txt") << "# a build tree\n";
  const std::vector<fs::path> dirs = plugin_search_dirs(nullptr, t.path / "bin/r2r-sim", "/usr/local/lib/r2r/plugins");
  for (const fs::path& d : dirs) EXPECT_NE(d, "/usr/local/lib/r2r/plugins");
  EXPECT_EQ(dirs.back(), t.path / "lib/r2r/plugins");
  // This test itself runs from the build tree: its default directories never include the machine's.
  ASSERT_EQ(unsetenv("R2R_PLUGIN_PATH"), 0);
  for (const fs::path& d : default_plugin_dirs()) EXPECT_NE(d, local_plugin_dir()) << d;
}

// An id in two directories is the first one's (a user's or the administrator's plugin shadows the installed
// one); two files of one id within that directory stay ambiguous.
TEST(Loader, TheFirstDirectoryWithTheIdShadowsTheLaterOnes) {
  const TempDir t;
  const fs::path first = t.path / "first", second = t.path / "second";
  fs::create_directories(first);
  fs::create_directories(second);
  const fs::path dup_a = kDuplicate / plugin_file_name("fixture_dup_a");  // declares id fixture_dup
  fs::copy_file(dup_a, first / plugin_file_name("fixture_dup_a"));
  fs::copy_file(dup_a, second / plugin_file_name("fixture_dup_a"));

  PluginLoad l = find_strategy("fixture_dup", {first, second});
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->file.parent_path(), fs::canonical(first));
  l = find_strategy("fixture_dup", {second, first});
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->file.parent_path(), fs::canonical(second));

  const PluginScan scan = scan_strategy_plugins({first, second});
  ASSERT_EQ(scan.plugins.size(), 1u);
  EXPECT_EQ(scan.plugins[0].file.parent_path(), fs::canonical(first));
  ASSERT_EQ(scan.shadowed.size(), 1u);
  EXPECT_EQ(scan.shadowed[0].file.parent_path(), fs::canonical(second));
  EXPECT_TRUE(scan.errors.empty());

  // A directory with two files of the id is refused when it comes first, shadowed when it comes later.
  l = find_strategy("fixture_dup", {first, kDuplicate});
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->file.parent_path(), fs::canonical(first));
  l = find_strategy("fixture_dup", {kDuplicate, first});
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error.kind, PluginErrorKind::duplicate_id);
  EXPECT_TRUE(contains(l.error.message, kDuplicate.filename().string())) << l.error.message;
  EXPECT_FALSE(contains(l.error.message, first.string())) << l.error.message;
}

TEST(Loader, PluginPathParsing) {
  EXPECT_TRUE(plugin_path_from_env(nullptr).empty());
  EXPECT_TRUE(plugin_path_from_env("").empty());
  const std::vector<fs::path> d = plugin_path_from_env(":/a::/b/c:");
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0], "/a");
  EXPECT_EQ(d[1], "/b/c");
}

// ABI 1.1 appended θ10 (the extended model, §11): a plugin built against 1.0 loads and runs unchanged, is
// asked with θ1..θ9 and never sees θ10; a problem that adapts θ10 is refused before the plugin is created.
TEST(Loader, AbiOneZeroPluginStillRunsAndIsRefusedThetaTen) {
  const PluginLoad l = load_strategy_plugin(fs::path(R2R_TEST_FIXTURE_DIR) / "legacy" / plugin_file_name("fixture_legacy"));
  ASSERT_TRUE(l.ok()) << l.error.message;
  EXPECT_EQ(l.plugin->api_minor, 0u);

  StrategyProblem plain = test::make_problem(Mapping::stops);
  StrategyCreate c = StrategyInstance::create(*l.plugin, plain);
  ASSERT_TRUE(c.ok()) << c.error.message;
  StrategyInstance& s = *c.instance;
  for (std::int64_t op = 1; op <= 3; ++op) {
    Theta t;
    const StrategyStatus st = s.ask(&t);
    ASSERT_TRUE(st.ok()) << st.message;  // the fixture refuses any n but 9
    EXPECT_EQ(t(1), plain.theta_nominal(1) * (1.0 + 0.001 * static_cast<double>(op - 1)));
    EXPECT_EQ(t(10), 0.0);
    test::SyntheticOperation o(op, t, 1.0);
    ASSERT_TRUE(s.tell(o.obs).ok());
  }
  Theta best;
  double cost = 0;
  ASSERT_TRUE(s.best(&best, &cost).ok());
  EXPECT_EQ(best(10), 0.0);

  // The extended model with θ10 fixed at a nominal value: the 1.0 plugin runs, θ10 is the host's.
  StrategyProblem fixed = plain;
  fixed.eddy = true;
  fixed.theta_nominal(10) = 2e-4;
  fixed.adapted = default_adapted(Mapping::stops);
  StrategyCreate f = StrategyInstance::create(*l.plugin, fixed);
  ASSERT_TRUE(f.ok()) << f.error.message;
  Theta t;
  ASSERT_TRUE(f.instance->ask(&t).ok());
  EXPECT_EQ(t(10), 2e-4);

  StrategyProblem eddy = plain;
  eddy.eddy = true;  // default adapted: θ1..θ6, θ8, θ9, θ10
  const StrategyCreate r = StrategyInstance::create(*l.plugin, eddy);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error.kind, PluginErrorKind::model_unsupported);
  EXPECT_TRUE(contains(r.error.message, "ABI 1.0")) << r.error.message;
  EXPECT_TRUE(contains(r.error.message, "theta10")) << r.error.message;
  EXPECT_TRUE(contains(r.error.message, "r2r_strategy_fixture_legacy.so")) << r.error.message;
}

TEST(Loader, ErrorKindNamesAreStable) {
  EXPECT_STREQ(to_string(PluginErrorKind::model_unsupported), "model_unsupported");
  EXPECT_STREQ(to_string(PluginErrorKind::abi_mismatch), "abi_mismatch");
  EXPECT_STREQ(to_string(PluginErrorKind::duplicate_id), "duplicate_id");
  EXPECT_STREQ(to_string(PluginErrorKind::create_failed), "create_failed");
}

}  // namespace
}  // namespace r2r
