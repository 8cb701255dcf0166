# `make mutate`: reads `mutmut results --all true` ("    pco.plan.x_f__mutmut_3: killed"), prints
# each module's killed / mutants and the mutants that survived or were not checked.
BEGIN { n = split(modules, wanted, " ") }
{
    name = $1; sub(/:$/, "", name); status = $2
    for (i = 1; i <= n; i++) {
        if (index(name, wanted[i] ".x") == 1) {
            total[wanted[i]]++; all++
            if (status == "killed") { killed[wanted[i]]++; done++ }
            else survivors = survivors "  " name " (" status ")\n"
        }
    }
}
END {
    for (i = 1; i <= n; i++) {
        m = wanted[i]
        if (total[m]) printf "%-24s %4d / %4d killed  %5.1f %%\n", m, killed[m], total[m], 100 * killed[m] / total[m]
    }
    if (all) printf "%-24s %4d / %4d killed  %5.1f %%\n", "all", done, all, 100 * done / all
    if (survivors != "") printf "not killed (mutmut show NAME):\n%s", survivors
}
