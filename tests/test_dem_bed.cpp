// The co-simulation's particle bed (MODEL.md section 8): a small bed settles into its bin, sorted and
// bonded; the study's three sets share one arrangement and differ only in their bonds; bed files
// round-trip exactly and refuse damage; a builder resumes bit-identically.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "ntsu/dem_studies/bed.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/reference_data.hpp"
#include "ntsu/soil_surrogate/dem/bed.hpp"

namespace dem = ntsu::soil_surrogate::dem;
namespace fd = ntsu::field_data;
namespace fs = std::filesystem;

namespace {

/// A 250 x 120 x 50 mm bed (about 1,700 particles), settled once for the tests that need one.
dem::BedSetup small_setup() {
  dem::BedSetup s;
  s.length_m = 0.25;
  s.width_m = 0.12;
  s.height_m = 0.05;
  s.seed = 3;
  // A shallow bed keeps a residual jitter of about 3e-6 of its weight times its height (particles
  // of ~2 mm/s at the walls): at rest by this looser criterion after about 0.5 s.
  s.settle_energy_fraction = 1e-5;
  return s;
}
/// A 100 x 60 x 30 mm bed (about 200 particles) for the tests that settle several.
dem::BedSetup tiny_setup() {
  dem::BedSetup s;
  s.length_m = 0.10;
  s.width_m = 0.06;
  s.height_m = 0.03;
  s.seed = 5;
  return s;
}

const dem::BedBuilder& settled_small() {
  static const std::unique_ptr<dem::BedBuilder> b = [] {
    auto p = std::make_unique<dem::BedBuilder>(fd::study_dem_params("calibrated"), small_setup(), 2);
    while (!p->settled()) p->advance(2000);
    return p;
  }();
  return *b;
}

class TempDir {
 public:
  TempDir() {
    dir_ = fs::temp_directory_path() / ("ntsu-bed-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    fs::create_directories(dir_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  [[nodiscard]] fs::path operator/(const std::string& name) const { return dir_ / name; }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
};

std::string read_bytes(const fs::path& f) { return fd::read_text_file(f); }
void write_bytes(const fs::path& f, const std::string& s) { std::ofstream(f, std::ios::binary) << s; }

/// The InputError message of f(), or "" when it throws none.
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const ntsu::InputError& e) {
    return e.what();
  }
  return "";
}

void expect_same_particles(const dem::Bed& a, const dem::Bed& b) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    ASSERT_EQ(a.positions[i].x, b.positions[i].x) << i;
    ASSERT_EQ(a.positions[i].y, b.positions[i].y) << i;
    ASSERT_EQ(a.positions[i].z, b.positions[i].z) << i;
    ASSERT_EQ(a.radii[i], b.radii[i]) << i;
  }
  EXPECT_EQ(a.bonds, b.bonds);
}

}  // namespace

TEST(DemBed, SettlesIntoItsBinSortedByXAndBonded) {
  const auto& b = settled_small();
  const dem::DemParams p = fd::study_dem_params("calibrated");
  const dem::Bed bed = b.finish("calibrated", p);
  const dem::BedSetup s = small_setup();
  const dem::Box bin = s.bin(p);
  EXPECT_EQ(bin.x_min_m, 0.0);
  EXPECT_EQ(bin.x_max_m, 0.25);
  EXPECT_EQ(bin.y_min_m, -0.06);
  EXPECT_EQ(bin.y_max_m, 0.06);
  EXPECT_GT(bin.z_max_m, 1.5 * s.height_m);  // the fill lattice is about 1.7 times the bed
  ASSERT_EQ(bed.positions.size(), s.particles(p));
  EXPECT_GT(bed.positions.size(), 1500u);
  EXPECT_LT(bed.positions.size(), 2000u);

  // settled below the lattice's top, to about the bed height
  EXPECT_TRUE(bed.settled_to_rest);
  EXPECT_GE(bed.settle_time_s, s.settle_min_s);
  EXPECT_LT(bed.settle_time_s, s.settle_max_s);
  EXPECT_GT(bed.surface_m, 0.8 * s.height_m);
  EXPECT_LT(bed.surface_m, 1.25 * s.height_m);
  for (std::size_t i = 0; i < bed.positions.size(); ++i) {
    const auto& x = bed.positions[i];
    ASSERT_GT(x.z, 0.0);
    ASSERT_LT(x.z + bed.radii[i], 0.5 * (bin.z_max_m + s.height_m));
    ASSERT_GT(x.x, 0.0);
    ASSERT_LT(x.x, s.length_m);
    ASSERT_LT(std::abs(x.y), 0.5 * s.width_m);
    ASSERT_GE(bed.radii[i], 0.95 * p.particle_radius_m);
    ASSERT_LE(bed.radii[i], 1.05 * p.particle_radius_m);
  }
  // sorted by x; bonds i < j, sorted, unique, each within the pair's contact radii
  EXPECT_TRUE(std::is_sorted(bed.positions.begin(), bed.positions.end(), [](auto a, auto c) { return a.x < c.x; }));
  ASSERT_GT(bed.bonds.size(), 2 * bed.positions.size());
  EXPECT_TRUE(std::is_sorted(bed.bonds.begin(), bed.bonds.end()));
  EXPECT_EQ(std::adjacent_find(bed.bonds.begin(), bed.bonds.end()), bed.bonds.end());
  const double contact_factor = p.contact_radius_m / p.particle_radius_m;
  for (const auto& [i, j] : bed.bonds) {
    ASSERT_LT(i, j);
    ASSERT_LT(j, bed.positions.size());
    const auto &a = bed.positions[i], &c = bed.positions[j];
    const double d = std::sqrt((a.x - c.x) * (a.x - c.x) + (a.y - c.y) * (a.y - c.y) + (a.z - c.z) * (a.z - c.z));
    ASSERT_LT(d, contact_factor * (bed.radii[i] + bed.radii[j]));
  }
  EXPECT_EQ(bed.surface_m, dem::bed_surface_height_m(b.engine()));
}

TEST(DemBed, TheThreeSetsShareTheArrangementAndDifferInTheirBonds) {
  const auto& b = settled_small();
  std::vector<dem::Bed> beds;
  for (const char* set : {"calibrated", "scaled_1", "scaled_2"}) {
    const ntsu::studies::BedParams bp = ntsu::studies::resolve_bed_params(std::string(set), std::nullopt);
    // every set is packed with the calibrated set's parameters
    EXPECT_TRUE(dem::differing_param_keys(bp.packing, fd::study_dem_params("calibrated")).empty()) << set;
    beds.push_back(b.finish(set, bp.params));
    EXPECT_EQ(beds.back().set, set);
  }
  expect_same_particles(beds[0], beds[1]);
  expect_same_particles(beds[0], beds[2]);
  // they differ in their bonds: Table 3's values, and each set's own calibrated bond scale (issue 11, item 0)
  const std::vector<std::string> bond_keys{"bond.normal_stiffness_per_area_N_per_m3", "bond.shear_stiffness_per_area_N_per_m3",
                                           "bond.critical_normal_stress_Pa", "bond.critical_shear_stress_Pa", "bond.scale"};
  EXPECT_EQ(dem::differing_param_keys(beds[0].params, beds[1].params), bond_keys);
  EXPECT_EQ(dem::differing_param_keys(beds[0].params, beds[2].params), bond_keys);
  EXPECT_EQ(beds[1].params.bond.normal_stiffness_per_area_N_per_m3, 5e5);
  EXPECT_EQ(beds[2].params.bond.critical_normal_stress_Pa, 5e5);
  for (std::size_t k = 0; k < beds.size(); ++k)
    EXPECT_EQ(beds[k].params.bond.scale, fd::set_bond_scale(beds[k].set).scale) << beds[k].set;

  // a set with other contact parameters cannot share the packing
  dem::DemParams other = fd::study_dem_params("calibrated");
  other.soil_soil.static_friction = 0.3;
  const std::string e = input_error([&] { (void)b.finish("mine", other); });
  EXPECT_NE(e.find("soil_soil.static_friction"), std::string::npos) << e;
}

TEST(DemBed, SameSeedAndSizeGiveTheSameBedFileForEverySet) {
  // the whole command, for two sets: the same payload (particles and bonds), other parameters
  TempDir tmp;
  std::vector<fd::BedFile> files;
  for (const char* set : {"calibrated", "scaled_2"}) {
    ntsu::studies::BedOptions o;
    o.set = set;
    o.length_m = 0.10;
    o.width_m = 0.06;
    o.height_m = 0.03;
    o.seed = 5;
    o.threads = 2;
    o.progress = false;
    o.handle_signals = false;
    o.out = tmp / (std::string(set) + ".bed");
    const auto rep = ntsu::studies::run_bed(o);
    EXPECT_FALSE(rep.interrupted);
    EXPECT_NE(rep.text.find("particles"), std::string::npos);
    EXPECT_FALSE(fs::exists(tmp / (std::string(set) + ".bed.checkpoint.bin")));
    files.push_back(fd::read_bed_file(*o.out));
  }
  EXPECT_EQ(files[0].sha256, files[1].sha256);
  expect_same_particles(files[0].bed, files[1].bed);
  EXPECT_FALSE(dem::differing_param_keys(files[0].bed.params, files[1].bed.params).empty());
  EXPECT_EQ(files[0].header["provenance"]["seed"], 5);
  EXPECT_EQ(files[1].header["set"], "scaled_2");
}

TEST(DemBed, FileRoundTripIsExact) {
  TempDir tmp;
  const dem::Bed bed = settled_small().finish("scaled_1", fd::study_dem_params("scaled_1"));
  const fs::path f = tmp / "b.bed";
  fd::write_bed_file(f, bed, {{"command", "test"}});
  const fd::BedFile r = fd::read_bed_file(f);
  expect_same_particles(bed, r.bed);
  EXPECT_EQ(r.bed.set, "scaled_1");
  EXPECT_TRUE(dem::differing_param_keys(r.bed.params, bed.params).empty());
  EXPECT_EQ(r.bed.setup.length_m, bed.setup.length_m);
  EXPECT_EQ(r.bed.setup.width_m, bed.setup.width_m);
  EXPECT_EQ(r.bed.setup.height_m, bed.setup.height_m);
  EXPECT_EQ(r.bed.setup.seed, bed.setup.seed);
  EXPECT_EQ(r.bed.setup.settle_energy_fraction, bed.setup.settle_energy_fraction);
  EXPECT_EQ(r.bed.surface_m, bed.surface_m);
  EXPECT_EQ(r.bed.settle_time_s, bed.settle_time_s);
  EXPECT_EQ(r.bed.settled_to_rest, bed.settled_to_rest);
  // the header: one line, then exactly the payload it describes
  const std::string text = read_bytes(f);
  const auto eol = text.find('\n');
  EXPECT_EQ(text.substr(0, 22), "{\"format\":\"ntsu-bed\",\"");
  EXPECT_EQ(r.sha256, fd::sha256_hex(std::string_view(text).substr(eol + 1)));
  EXPECT_EQ(r.header["payload_sha256"], r.sha256);
  EXPECT_EQ(r.header["particles"], bed.positions.size());
  EXPECT_EQ(r.header["bonds"], bed.bonds.size());
  EXPECT_EQ(text.size() - eol - 1, 32 * bed.positions.size() + 8 * bed.bonds.size());
  EXPECT_EQ(r.header["provenance"]["command"], "test");
  EXPECT_EQ(r.header["params"]["bond"]["normal_stiffness_per_area_N_per_m3"], 5e5);
  // written again, the same bytes
  fd::write_bed_file(tmp / "c.bed", r.bed, {{"command", "test"}});
  EXPECT_EQ(read_bytes(tmp / "c.bed"), text);
}

TEST(DemBed, DamagedOrForeignFilesAreRefusedNamingTheFile) {
  TempDir tmp;
  const dem::Bed bed = settled_small().finish("calibrated", fd::study_dem_params("calibrated"));
  const fs::path good = tmp / "good.bed";
  fd::write_bed_file(good, bed, {});
  const std::string text = read_bytes(good);
  const auto eol = text.find('\n');
  const auto refused = [&](const std::string& content, const std::string& why) {
    const fs::path f = tmp / "bad.bed";
    write_bytes(f, content);
    const std::string e = input_error([&] { (void)fd::read_bed_file(f); });
    EXPECT_NE(e.find(f.string()), std::string::npos) << why << ": " << e;
    return e;
  };
  // one flipped byte in the particles, in the bonds, in the header's parameters
  for (std::size_t at : {eol + 1 + 1000, text.size() - 5}) {
    std::string t = text;
    t[at] = static_cast<char>(t[at] ^ 0x10);
    const std::string e = refused(t, "flipped payload byte");
    EXPECT_NE(e.find("damaged"), std::string::npos) << e;
    EXPECT_NE(e.find("SHA-256"), std::string::npos) << e;
  }
  {
    std::string t = text;
    const auto at = t.find("\"shear_modulus_Pa\":790000");
    ASSERT_NE(at, std::string::npos);
    t[at + 20] = '8';  // 790000 -> 780000: still valid JSON
    EXPECT_NE(refused(t, "header").find("damaged: its header"), std::string::npos);
  }
  // truncated: by one bond, by half, to the header only
  for (std::size_t size : {text.size() - 8, text.size() / 2, eol + 1}) {
    const std::string e = refused(text.substr(0, size), "truncated");
    EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  }
  EXPECT_NE(refused(text + "x", "trailing").find("after the particles"), std::string::npos);
  EXPECT_NE(refused("", "empty").find("not an ntsu bed file"), std::string::npos);
  EXPECT_NE(refused("depth_mm,ci_MPa\n0,1\n", "csv").find("not an ntsu bed file"), std::string::npos);
  EXPECT_NE(refused("{\"format\":\"other\"}\n", "other format").find("not an ntsu bed file"), std::string::npos);
  {
    std::string t = text;
    const auto at = t.find("\"version\":1");
    ASSERT_NE(at, std::string::npos);
    t[at + 10] = '7';
    EXPECT_NE(refused(t, "version").find("version 7"), std::string::npos);
  }
  const std::string missing = input_error([&] { (void)fd::read_bed_file(tmp / "none.bed"); });
  EXPECT_NE(missing.find("none.bed"), std::string::npos) << missing;
}

TEST(DemBed, ABedOfAnotherSetIsRefusedNamingEveryDifferingKey) {
  TempDir tmp;
  const fs::path f = tmp / "cal.bed";
  fd::write_bed_file(f, settled_small().finish("calibrated", fd::study_dem_params("calibrated")), {});
  const fd::BedFile bed = fd::read_bed_file(f);
  EXPECT_NO_THROW(fd::check_bed_params(bed, fd::study_dem_params("calibrated"), "calibrated", f));
  const std::string e = input_error([&] { fd::check_bed_params(bed, fd::study_dem_params("scaled_1"), "scaled_1", f); });
  for (const char* s : {"cal.bed", "calibrated", "scaled_1", "bond.normal_stiffness_per_area_N_per_m3",
                        "bond.shear_stiffness_per_area_N_per_m3", "bond.critical_normal_stress_Pa", "bond.critical_shear_stress_Pa"})
    EXPECT_NE(e.find(s), std::string::npos) << s << " in: " << e;
  EXPECT_EQ(e.find("soil.shear_modulus_Pa"), std::string::npos) << e;

  // the rolling model is part of the bed's record: read back, and a bed of the other refused
  dem::DemParams cdt = fd::study_dem_params("calibrated");
  cdt.rolling_model = dem::RollingModel::constant_torque;
  EXPECT_EQ(fd::dem_params_json(fd::study_dem_params("calibrated")).at("simulation").count("rolling_model"), 0u);
  EXPECT_EQ(fd::dem_params_from_json(fd::dem_params_json(cdt), "j").rolling_model, dem::RollingModel::constant_torque);
  const std::string r = input_error([&] { fd::check_bed_params(bed, cdt, "cdt", f); });
  EXPECT_NE(r.find("simulation.rolling_model: the bed's epsd2, asked constant_torque"), std::string::npos) << r;
}

TEST(DemBed, BuilderContinuesBitIdenticallyAcrossACheckpointAndThreadCounts) {
  const dem::DemParams p = fd::study_dem_params("calibrated");
  const auto finish = [&](dem::BedBuilder& b) {
    while (!b.settled()) b.advance(1000);
    return b.finish("calibrated", p);
  };
  dem::BedBuilder whole(p, tiny_setup(), 1);
  const dem::Bed a = finish(whole);
  dem::BedBuilder part(p, tiny_setup(), 2);
  EXPECT_EQ(part.advance(1234), 1234u);  // not a multiple of the settling check
  EXPECT_FALSE(part.settled());
  EXPECT_GT(part.progress(), 0.0);
  EXPECT_LT(part.progress(), 1.0);
  std::stringstream buf;
  part.save(buf);
  dem::BedBuilder resumed = dem::BedBuilder::load(buf, 2);
  EXPECT_EQ(resumed.engine().counters().steps, 1234u);
  const dem::Bed b = finish(resumed);
  expect_same_particles(a, b);
  EXPECT_EQ(a.settle_time_s, b.settle_time_s);
  EXPECT_EQ(a.surface_m, b.surface_m);
  EXPECT_EQ(whole.engine().counters().steps, resumed.engine().counters().steps);
  EXPECT_EQ(resumed.progress(), 1.0);
  // a damaged state is refused
  std::string bytes = buf.str();
  std::stringstream bad(bytes.substr(0, 12));
  EXPECT_THROW((void)dem::BedBuilder::load(bad, 1), std::runtime_error);
}

TEST(DemBed, InvalidSetUpIsRefusedNamingTheKey) {
  const dem::DemParams p = fd::study_dem_params("calibrated");
  const auto first = [&](dem::BedSetup s) {
    const auto v = s.validate(p);
    return v.empty() ? std::string() : v.front();
  };
  EXPECT_EQ(first(dem::BedSetup{}), "");
  dem::BedSetup s;
  s.length_m = 0.0;
  EXPECT_EQ(first(s).rfind("length: must be in (0, 100] m (got 0)", 0), 0u) << first(s);
  s = {};
  s.width_m = -0.6;
  EXPECT_EQ(first(s).rfind("width: must be in", 0), 0u) << first(s);
  s = {};
  s.height_m = 0.015;  // under two particle diameters
  EXPECT_EQ(first(s).rfind("height: too small for the particles", 0), 0u) << first(s);
  s = {};
  s.width_m = 0.03;
  EXPECT_EQ(first(s).rfind("width: too small for the particles", 0), 0u) << first(s);
  s = {};
  s.length_m = s.width_m = 100.0;
  s.height_m = 50.0;
  EXPECT_NE(first(s).find("more than the"), std::string::npos) << first(s);
  s = {};
  s.settle_max_s = 0.1;
  EXPECT_EQ(first(s).rfind("settle_max_s", 0), 0u) << first(s);
  s = {};
  s.length_m = 0.0;
  EXPECT_THROW(dem::BedBuilder(p, s, 1), ntsu::InputError);
  // the study's bin: about 1.5e5 particles per metre
  const double per_metre = static_cast<double>(dem::BedSetup{}.particles(p)) / 3.0;
  EXPECT_GT(per_metre, 1.3e5);
  EXPECT_LT(per_metre, 1.6e5);
  // --set and --params together are refused
  EXPECT_THROW((void)ntsu::studies::resolve_bed_params(std::string("scaled_1"),
                                                       fs::path(NTSU_SOURCE_DIR) / "field_data/dem/study_calibrated.toml"),
               ntsu::InputError);
  const auto file = ntsu::studies::resolve_bed_params(std::nullopt, fs::path(NTSU_SOURCE_DIR) / "field_data/dem/study_calibrated.toml");
  EXPECT_EQ(file.set, "file:study_calibrated.toml");
  EXPECT_TRUE(dem::differing_param_keys(file.packing, file.params).empty());
}
