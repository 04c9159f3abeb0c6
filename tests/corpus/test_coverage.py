"""docs/coverage.md lists every production of the TeleoR 1.0 EBNF grammar and every
built-in of the 1.0 listing, each supported one with an example that occurs in the named
corpus program; a built-in marked supported is one the engine or runtime really provides,
and one marked not supported is not silently accepted at run time."""

from __future__ import annotations

import re
from pathlib import Path

from teleor.logic import builtins as B
from teleor.logic import meta as META
from teleor.logic import qulog as Q
from teleor.model.registry import (AGENT_BELIEFS, COORDINATION_RELATIONS, EVALUATOR_ACTIONS,
                                   UNSUPPORTED)
from teleor.runtime import actions as ACT

ROOT = Path(__file__).resolve().parent.parent.parent
DOC = ROOT / "docs" / "coverage.md"
CORPUS = Path(__file__).parent

# The productions of the manual's EBNF (Appendix C), by name.
PRODUCTIONS = """
anynum query basic_query program_item enum_definition macro_definition definition_head
enum_type macro_type macro_type_expression type_expression code_type_expression
fun_type_expression rel_type_expression dyn_type_expression act_type_expression
tel_type_expression bracketed_type_seq mode_annotation bracketed_annotated_type_seq
annotated_type_expression inner_annotated_type_expression declaration fun_declaration
unannotated_declaration annotated_declaration global_num_declaration rel_rule_body
act_rule_body fun_rule_body tel_procedure_body conditions a_condition exists_a_condition
exists_conditions simple_condition qeqrhs qeqrhs_string_term qeqrhs_list_term action_seq
action case_alt receive_alt except_alt tel_rule tr_rule_LHS while_commit tr_rule_RHS
tr_action tr_timed_seq simple_tr_action tr_pp_action simple_tr_pp_action term simple_term
set_comprehension list_comprehension atom_seq var_seq var_type_seq atom_or_simple_compound
simple_compound simple_type_compound compound_term bracketed_arg_seq bracketed_type_arg_seq
tuple bracketed_var_seq arg_seq test_op global_num_op simple_string_term simple_list_term
set_term list_term list_tail pedro_handle agent_handle set_op arith_op
""".split()

# The named built-ins of the 1.0 listing (Appendix A); operators are in the grammar.
LISTING = """
abs acos actions allowed_act_call allowed_dyn_call allowed_rel_call append asin atan atan2
between call ceiling close collect_simple_terms connect_to_pedro control_device copy_term cos
delete deregister_from_pedro diff disconnect_from_pedro do e exec_time exit exit_thread
false filter filter_map floor flush_output forget forget_remember fork fork_light
get_active_resources get_line get_waiting_resources handle_invalid_message handle_message
handle_robotic_actions handle_template_message hash_table_insert hash_table_lookup
hash_table_remove hash_table_search in init_message_handler init_percept_handler inter
is_thread isa kill_agent kill_task log log_list map max member min mod now open
overlapping_resources peek peek_messages pi poll_sensors post_process_percepts prod put_line
qmain raise random_int random_num random_seed range re_match read_op_term read_term
received_message refresh_bs register_with_pedro remember remember_for remote_query_call
resources resources_hook respond_remote_query reverse round running same_agent_handle
same_thread_handle send_robotic_message set_default_message_thread sin sort sqrt start_agent
start_embedded_agent start_named_task start_task start_time str string2term sub_string
subscribe sum tan task template term2list term2string this_agent_name this_process_name
this_task_name this_thread_name thread_sleep time_ to_thread tolist toset transform_subterms
true type union unsubscribe var waiting writeDebug write_list write_list_to_string
write_op_term ground nonvar
""".split()
# (ground/1 and nonvar/1 are goal forms of 1.0's loader rather than declared built-ins)

STATUSES = ("supported", "partly", "not supported")
# provided by the evaluator and the agent themselves (not in a registry of built-ins)
EVALUATOR = ({"thread_sleep", "type", "true", "false", "in", "call", "to_thread", "union",
              "diff", "inter"} | {k[0] for k in EVALUATOR_ACTIONS}
             | {k[0] for k in COORDINATION_RELATIONS} | {k[0] for k in AGENT_BELIEFS})


# the hooks the agent calls (others are only accepted as definitions); the arbiter asks
# overlapping_resources (tests/semantics/test_overlapping_resources.py)
CALLED_HOOKS = {("handle_message", 2), ("handle_invalid_message", 2), ("resources_hook", 0),
                ("post_process_percepts", 2), ("overlapping_resources", 2),
                # an embedded agent's (teleor/runtime/embedded.py)
                ("poll_sensors", 1), ("control_device", 2)}


def rows(section: str) -> dict[str, list[str]]:
    text = DOC.read_text()
    part = text.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    out = {}
    for line in part.splitlines():
        m = re.match(r"\| `([^`]+)` \|(.*)\|\s*$", line)
        if m:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(2))]
            out[m.group(1)] = cells
    return out


def _unescape(text: str) -> str:
    return text.replace("\\|", "|")


def test_every_production_is_in_the_table_with_an_example_where_supported() -> None:
    table = rows("Grammar productions")
    assert sorted(table) == sorted(PRODUCTIONS)
    for name, (status, example, file, note) in table.items():
        assert status in STATUSES, name
        if status == "supported":
            snippet = _unescape(example.strip("`"))
            path = (ROOT / file) if file.startswith("tests/") else CORPUS / file
            assert path.exists(), (name, file)
            assert snippet in path.read_text(), (name, snippet, file)
        else:
            assert note, f"{name}: a production not fully supported needs the reason"


def _runtime_provides(name: str) -> bool:
    arities = range(0, 8)
    return (name in EVALUATOR or any(
        ((name, a) in B.LIST_RELATIONS and (name, a) not in UNSUPPORTED)
        or (name, a) in META.CONTEXT_RELATIONS or (name, a) in B.BUILTIN_FUNCTIONS
        or (name, a) in Q.TERM_FUNCTIONS or (name, a) in Q.CONTEXT_FUNCTIONS
        or ((name, a) in ACT.BUILTIN_ACTIONS and (name, a) not in UNSUPPORTED
            and ACT.BUILTIN_ACTIONS[(name, a)].__name__ != "fail")
        or (name, a) in CALLED_HOOKS for a in arities))


def test_every_builtin_is_in_the_table_and_supported_means_provided() -> None:
    table = rows("Built-ins")
    assert sorted(table) == sorted(LISTING)
    for name, (status, file, note) in table.items():
        assert status in STATUSES, name
        if status == "supported":
            assert _runtime_provides(name), f"{name} is marked supported but nothing runs it"
            path = CORPUS / file
            assert path.exists(), (name, file)
            text = path.read_text()
            assert (name + "(" in text or f" {name} " in text), (name, file)
        elif status == "not supported":
            assert note, f"{name}: say why it is not supported"
            assert not _runtime_provides(name), f"{name} is provided: mark it supported"
        else:
            assert note, f"{name}: say what is missing"
