#pragma once
// Words quoted for a POSIX shell: one function for every command line the `swarm` tools write
// for a shell to run (the job scripts and job files of `swarm experiment --emit`, the runs'
// log.txt lines, the hints they print, and the commands `swarm launch --hosts` runs over ssh).

#include <string>
#include <vector>

namespace swarm {

/// `word` quoted for a POSIX shell: as is when it has only characters no shell treats specially
/// (letters, digits and `_-+=./:,@%`), else in single quotes, each `'` written as `'\''`. Any
/// other character (new line, back-quote, `$`, `~`, `{`, `!`, `#`, blank, non-ASCII byte), and
/// the empty word, is quoted.
std::string shell_word(const std::string& word);

/// The words quoted and joined by spaces: a POSIX shell runs it as exactly these words.
std::string shell_line(const std::vector<std::string>& words);

}  // namespace swarm
