#include "scene_input.h"

#include "parameter_aliases.h"

#include "continuum/couette_scene.h"
#include "continuum/chute_scene.h"
#include "continuum/split_bottom_scene.h"
#include "dpm_chute_scene.h"
#include "intruder_scene.h"
#include "dpm_plate_shear_scene.h"
#include "dpm_split_bottom_scene.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iostream>
#include <iterator>
#include <regex>
#include <map>
#include <sstream>

namespace granflow
{
  namespace
  {
    std::string info_of(const dealii::ExceptionBase &e)
    {
      std::ostringstream s;
      e.print_info(s);
      std::string msg = s.str();
      msg.erase(0, msg.find_first_not_of(" \n"));
      while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' '))
        msg.pop_back();
      return msg;
    }

    std::string trim(std::string s)
    {
      const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
      return b == std::string::npos ? "" : s.substr(b, e - b + 1);
    }

    /// ParameterHandler keeps the last of two `set` lines for one entry
    /// without a word; in a scene file that is a typo or a leftover, and
    /// the run would use a value the user may not have meant. Refused,
    /// naming both lines.
    void refuse_repeated_entries(const std::string &text, const std::string &file)
    {
      std::istringstream              in(text);
      std::vector<std::string>        sections;
      std::map<std::string, unsigned> first_line;
      std::string                     line;
      for (unsigned n = 1; std::getline(in, line); ++n)
        {
          line = trim(line.substr(0, line.find('#')));
          if (line.rfind("subsection", 0) == 0 && line.size() > 10 &&
              (line[10] == ' ' || line[10] == '\t'))
            sections.push_back(trim(line.substr(10)));
          else if (line == "end" && !sections.empty())
            sections.pop_back();
          else if (line.rfind("set", 0) == 0 && line.size() > 3 &&
                   (line[3] == ' ' || line[3] == '\t') && line.find('=') != std::string::npos)
            {
              std::string key;
              for (const auto &sec : sections)
                key += sec + "/";
              key += trim(line.substr(3, line.find('=') - 3));
              const auto [it, fresh] = first_line.emplace(key, n);
              if (!fresh)
                throw InputError(file + ":" + std::to_string(n) + ": " + key +
                                 " is set a second time (first on line " +
                                 std::to_string(it->second) +
                                 "); keep one of the two lines");
            }
        }
    }
  } // namespace

  namespace
  {
    /// A JSON scene file as a property tree; a syntax error (a file cut
    /// short, a missing comma) names its line.
    boost::property_tree::ptree json_tree(const std::string &file)
    {
      boost::property_tree::ptree tree;
      try
        {
          boost::property_tree::read_json(file, tree);
        }
      catch (const boost::property_tree::json_parser_error &e)
        {
          throw InputError(file + ": line " + std::to_string(e.line()) + ": " + e.message() +
                           " (is the file complete, valid JSON?)");
        }
      return tree;
    }

    /// An entry of a JSON scene file is a value, or an object with a
    /// "value" (the form --print-parameters --format json writes).
    bool is_json_entry(const boost::property_tree::ptree &node)
    {
      return node.empty() || node.get_child_optional("value").has_value();
    }
    std::string json_value(const boost::property_tree::ptree &node)
    {
      return node.empty() ? node.data() : node.get<std::string>("value");
    }

    /// JSON scene files: ParameterHandler keeps the last of two equal keys
    /// without a word and reads an array as an empty value. The property
    /// tree keeps both keys and marks array elements by empty keys: both
    /// are refused, naming the entry.
    void refuse_json_duplicates_and_arrays(const boost::property_tree::ptree &tree,
                                           const std::string                 &file)
    {
      std::function<void(const boost::property_tree::ptree &, const std::string &)> walk =
        [&](const boost::property_tree::ptree &node, const std::string &path) {
          std::map<std::string, int> seen;
          for (const auto &child : node)
            {
              if (child.first.empty())
                throw InputError(file + ": the value of '" + path +
                                 "' is a JSON array; give it as one string, as in a .prm file "
                                 "(for example \"0.07 0.015; 0.08 0.015\")");
              const std::string name = path.empty() ? child.first : path + "/" + child.first;
              if (++seen[child.first] == 2)
                throw InputError(file + ": '" + name +
                                 "' is given twice; ParameterHandler would keep the last "
                                 "one without a word: remove one of them");
              walk(child.second, name);
            }
        };
      walk(tree, "");
    }

    /// Sets every entry of a JSON scene file, naming the entry that is
    /// unknown or has a value its pattern refuses. (ParameterHandler's own
    /// JSON reader names neither, and in deal.II 9.4 it misreads names with
    /// an underscore, e.g. "Min eps_hat factor", as if they were mangled.)
    void set_json_entries(dealii::ParameterHandler          &prm,
                          const boost::property_tree::ptree &tree,
                          const std::string                 &file)
    {
      std::vector<std::string> sections;
      std::function<void(const boost::property_tree::ptree &)> walk =
        [&](const boost::property_tree::ptree &node) {
          for (const auto &child : node)
            {
              std::string path;
              for (const auto &sec : sections)
                path += sec + "/";
              path += child.first;
              if (is_json_entry(child.second))
                {
                  std::string value;
                  try
                    {
                      value = json_value(child.second);
                      prm.set(child.first, value);
                    }
                  catch (const std::exception &)
                    {
                      for (std::size_t k = 0; k < sections.size(); ++k)
                        prm.leave_subsection();
                      throw InputError(file + ": '" + path + "' = '" + value +
                                       "': no such entry, or a value it does not take (see "
                                       "granflow --print-parameters SCENE for the entries and "
                                       "their patterns)");
                    }
                }
              else
                {
                  prm.enter_subsection(child.first);
                  sections.push_back(child.first);
                  walk(child.second);
                  sections.pop_back();
                  prm.leave_subsection();
                }
            }
        };
      walk(tree);
    }
  } // namespace

  const std::vector<std::string> &known_scenes()
  {
    static const std::vector<std::string> scenes = {"couette", "split_bottom", "chute", "dpm_chute", "dpm_plate_shear", "dpm_split_bottom",
                                                    "chute_intruders", "plane_shear_intruders"};
    return scenes;
  }

  std::string detect_scene(const std::string &file, const std::vector<std::string> &overrides)
  {
    for (const auto &o : overrides)
      if (trim(o.substr(0, o.find('='))) == "Scene")
        return trim(o.substr(o.find('=') + 1));
    if (std::filesystem::is_directory(file))
      throw InputError("'" + file + "' is a folder, not a scene file: give the path of a .prm "
                       "or .json file (an output folder's record of its run is " +
                       (std::filesystem::path(file) / "parameters.prm").string() + ")");
    std::ifstream in(file);
    if (!in)
      throw InputError("cannot open scene file '" + file + "'");
    const auto scene_list = [] {
      std::string s;
      for (const auto &n : known_scenes())
        s += (s.empty() ? "" : ", ") + n;
      return s;
    };
    if (file.size() > 5 && file.substr(file.size() - 5) == ".json")
      {
        const boost::property_tree::ptree tree = json_tree(file);
        if (const auto scene = tree.get_child_optional("Scene"); scene && is_json_entry(*scene))
          return json_value(*scene);
        throw InputError("scene file '" + file + "' has no top-level \"Scene\": \"...\" (one of: " +
                         scene_list() + ")");
      }
    const std::regex pattern(R"(^\s*set\s+Scene\s*=\s*([^#\s]+))");
    std::string      line;
    int              depth = 0;
    while (std::getline(in, line))
      {
        std::smatch       m;
        const std::string t = trim(line);
        if (t.rfind("subsection", 0) == 0)
          ++depth;
        else if (t == "end" || t.rfind("end ", 0) == 0 || t.rfind("end#", 0) == 0)
          --depth;
        else if (depth == 0 && std::regex_search(line, m, pattern))
          return m[1];
      }
    throw InputError("scene file '" + file + "' has no top-level 'set Scene = ...' (one of: " +
                     scene_list() + ")");
  }

  void declare_scene(dealii::ParameterHandler &prm, const std::string &scene)
  {
    const auto &k = known_scenes();
    if (std::find(k.begin(), k.end(), scene) == k.end())
      throw InputError("unknown scene '" + scene + "'");
    std::string names;
    for (const auto &n : k)
      names += (names.empty() ? "" : "|") + n;
    prm.declare_entry("Scene", scene, dealii::Patterns::Selection(names),
                      "Which scene this file describes; it decides the sections.");
    if (scene == "couette")
      declare_couette_parameters(prm);
    else if (scene == "split_bottom")
      declare_split_bottom_parameters(prm);
    else if (scene == "chute")
      declare_chute_parameters(prm);
    else if (scene == "dpm_chute")
      declare_dpm_chute_parameters(prm);
    else if (scene == "chute_intruders")
      declare_chute_intruders_parameters(prm);
    else if (scene == "plane_shear_intruders")
      declare_plane_shear_intruders_parameters(prm);
    else if (scene == "dpm_plate_shear")
      declare_dpm_plate_shear_parameters(prm);
    else if (scene == "dpm_split_bottom")
      declare_dpm_split_bottom_parameters(prm);
  }

  void read_scene(dealii::ParameterHandler &prm, const std::string &file,
                  const std::vector<std::string> &overrides)
  {
    try
      {
        const bool json = file.size() > 5 && file.substr(file.size() - 5) == ".json";
        if (json)
          {
            const boost::property_tree::ptree tree = json_tree(file);
            refuse_json_duplicates_and_arrays(tree, file);
            set_json_entries(prm, tree, file);
          }
        else if (std::ifstream in(file); in && file.size() > 4 &&
                                          file.substr(file.size() - 4) == ".prm")
          {
            // Old entry names are still read (app/parameter_aliases.h).
            std::string raw(std::istreambuf_iterator<char>(in), {});
            // A byte-order mark (some Windows editors write one) is no text.
            if (raw.rfind("\xEF\xBB\xBF", 0) == 0)
              raw.erase(0, 3);
            refuse_repeated_entries(raw, file);
            const std::string renamed = rename_old_entries_in_prm(prm, raw, file, std::cerr);
            // An old name beside its new one is the same entry set twice.
            refuse_repeated_entries(renamed, file);
            std::istringstream text(renamed);
            prm.parse_input(text, file, "", false);
            prm.assert_that_entries_have_been_set();
          }
        else
          prm.parse_input(file, "", false, true);
      }
    catch (const dealii::ExceptionBase &e)
      {
        throw InputError(file + ": " + info_of(e));
      }

    std::map<std::string, std::string> set_before;
    for (const auto &given : overrides)
      {
        const std::string o  = rename_old_entry_in_override(prm, given, std::cerr);
        const auto        eq = o.find('=');
        if (eq == std::string::npos)
          throw InputError("--set '" + o + "': expected Section/Entry=value");
        std::string path = trim(o.substr(0, eq));
        // Scripts add to a command line on purpose (the last --set wins,
        // as a later option does), but never without a word.
        if (const auto it = set_before.find(path); it != set_before.end() &&
                                                   it->second != trim(o.substr(eq + 1)) &&
                                                   dealii::Utilities::MPI::this_mpi_process(
                                                     MPI_COMM_WORLD) == 0)
          std::cerr << "granflow: --set " << path << " is given twice ('" << it->second
                    << "', then '" << trim(o.substr(eq + 1)) << "'): the last is used"
                    << std::endl;
        set_before[path] = trim(o.substr(eq + 1));
        const std::string value = trim(o.substr(eq + 1));
        std::vector<std::string> parts;
        for (std::size_t b = 0, e; b <= path.size(); b = e + 1)
          {
            e = path.find('/', b);
            if (e == std::string::npos)
              e = path.size();
            parts.push_back(trim(path.substr(b, e - b)));
          }
        std::size_t entered = 0;
        try
          {
            for (; entered + 1 < parts.size(); ++entered)
              prm.enter_subsection(parts[entered]);
            prm.set(parts.back(), value);
          }
        catch (const dealii::ExceptionBase &e)
          {
            for (; entered > 0; --entered)
              prm.leave_subsection();
            throw InputError("--set '" + o + "': no such parameter or invalid value: " +
                             info_of(e));
          }
        for (; entered > 0; --entered)
          prm.leave_subsection();
      }
  }
} // namespace granflow
