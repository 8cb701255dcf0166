# `make mutate`: reads `mutmut results --all true` ("    pco.report.plan.x_f__mutmut_3: killed"), prints
# each module's mutants killed (a test failed, or ran past its time) and the others by name; a
# package (pco.studies.curve) counts the mutants of all its modules.
BEGIN { n = split(modules, wanted, " ") }
{
    name = $1; sub(/:$/, "", name)
    module = name; sub(/\.[^.]*$/, "", module)  # less the function's (or method's) mutant
    status = $0; sub(/^ *[^ ]+: /, "", status)
    for (i = 1; i <= n; i++) {
        if (module == wanted[i] || index(module, wanted[i] ".") == 1) {
            total[wanted[i]]++; all++
            if (status == "killed" || status == "timeout") { killed[wanted[i]]++; done++ }
            else survivors = survivors "  " name " (" status ")\n"
        }
    }
}
END {
    for (i = 1; i <= n; i++) {
        m = wanted[i]
        if (total[m]) printf "%-26s %4d / %4d killed  %5.1f %%\n", m, killed[m], total[m], 100 * killed[m] / total[m]
    }
    if (all) printf "%-26s %4d / %4d killed  %5.1f %%\n", "all", done, all, 100 * done / all
    if (survivors != "") printf "not killed (.venv/bin/mutmut show NAME):\n%s", survivors
}
