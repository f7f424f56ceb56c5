// SPDX-License-Identifier: BSD-3-Clause
// Shared by the examples: VTK's messages turned into one line each.
#ifndef cqExampleErrors_h
#define cqExampleErrors_h

#include "vtkLogger.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkOutputWindow.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <fstream>
#include <iostream>
#include <string>

namespace cqexample
{
/// VTK's output window for an example: keeps the first error instead of
/// printing it, so that the example reports a failure in one line of its own;
/// warnings are printed in one line each. VTK prints a message in several
/// lines with its source location, through vtkLogger as well.
class FirstError : public vtkOutputWindow
{
public:
  static FirstError* New() { VTK_STANDARD_NEW_BODY(FirstError); }
  vtkTypeMacro(FirstError, vtkOutputWindow);

  /// Becomes VTK's output window and mutes vtkLogger's copy on stderr.
  void Install(const char* program)
  {
    this->Program = program;
    vtkOutputWindow::SetInstance(this);
    vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
  }
  void DisplayErrorText(const char* text) override
  {
    if (this->Message.empty())
    {
      this->Message = Strip(text);
    }
    if (this->PrintErrors)
    {
      std::cerr << this->Program << ": error: " << Strip(text) << "\n";
    }
  }
  void DisplayWarningText(const char* text) override
  {
    std::cerr << this->Program << ": warning: " << Strip(text) << "\n";
  }
  void DisplayGenericWarningText(const char* text) override { this->DisplayWarningText(text); }

  std::string Message;      ///< the first error, "" when there was none
  bool PrintErrors = false; ///< print every error too (interactive programs)

protected:
  FirstError() = default;

private:
  /// "ERROR: In file, line N\nvtkClass (0x...): message\n\n" -> "message"
  static std::string Strip(const char* text)
  {
    std::string s = text ? text : "";
    const size_t p = s.find("): ");
    s = p == std::string::npos ? s : s.substr(p + 3);
    return s.substr(0, s.find('\n'));
  }
  std::string Program = "vtk";
};

/// "program: what[: detail]" on stderr; returns the exit status 1.
inline int Fail(const char* program, const std::string& what, const std::string& detail = "")
{
  std::cerr << program << ": " << what << (detail.empty() ? "" : ": " + detail) << "\n";
  return 1;
}

/// Why `path` cannot be read as a .vtu file ("" when it can): checked before
/// reading, as the reader reports neither case in one line.
inline std::string UnreadableVtu(const std::string& path)
{
  if (!std::ifstream(path).good())
  {
    return "cannot open '" + path + "'";
  }
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  if (!reader->CanReadFile(path.c_str()))
  {
    return "'" + path + "' is not a .vtu (XML unstructured grid) file";
  }
  return "";
}

/// True when the only argument is --help or -h.
inline bool WantsHelp(int argc, char* argv[])
{
  return argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h");
}
} // namespace cqexample

#endif
